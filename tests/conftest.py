import jax
import pytest

# Strict mode: the science is float64, silent rank promotion hides shape bugs, and strict
# dtype promotion makes every mixing of dtypes (a float32 batch meeting a float64 constant,
# an int array meeting a float) an error instead of a silent cast.
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")


@pytest.fixture(scope="session")
def paper():
    import spinejax as sj

    return sj.Properties.paper_1970()


@pytest.fixture(scope="session")
def straight(paper):
    """The paper's column made straight (Y0 = 0): the case with closed-form answers."""
    return paper.replace(Y0=0.0)


# ---- uncertainty and sensitivity (tests/test_uq.py, tests/test_sensitivity.py) ----
# Every model run there uses this one small configuration (8 ms, 6 axial / 3 bending modes,
# 33 saved times) with chunks of 16, so the sharded solve compiles once per process.
_UQ_SMALL_MODEL = """
[model]
t_end = "8 ms"
n_save = 33
n_axial = 6
n_bending = 3
rtol = 1e-9
max_steps = 300
"""


@pytest.fixture(scope="session")
def uq_small():
    """``small(body, outputs=...)``: the TOML text of an uncertainty spec on the small
    model, ``body`` (dedented) holding its other tables."""
    import textwrap

    def small(body: str, outputs='["peak_stress_total", "peak_stress_bending", "dri"]') -> str:
        return f"outputs = {outputs}\n" + _UQ_SMALL_MODEL + textwrap.dedent(body)

    return small


# ---- scheduling -------------------------------------------------------------------------
# `--dist loadfile` hands whole files to the workers in collection order, and a file handed
# out last can leave the other worker idle for minutes (measured: 113 s of 1310 on two
# workers). Handing out the longest files first (their measured total time, CI machine,
# 2026-12-16; longest first is the classic list-scheduling rule) shortens the tail. The
# order inside a file is kept.
_LONGEST_FIRST = (
    "test_model_gradients.py",
    "test_fit.py",
    "test_tangent.py",
    "test_model_dynamics.py",
    "test_stress.py",
    "test_reference_fd.py",
    "test_cli.py",
    "test_notebooks.py",
    "test_seat.py",
    "test_posterior.py",
    "test_refinements.py",
    "test_uq.py",
    "test_packed.py",
    "test_profiles.py",
    "test_eccentricity.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept
