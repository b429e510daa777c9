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
