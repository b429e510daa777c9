"""``run_mc``: a Monte Carlo run streamed chunk by chunk to a folder (parquet chunks listed
in manifest.json), resumable where it stopped, then summarized."""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np

from .._errors import OptionError, OutputError, SpecError
from .._inputs.properties import PROPERTY_FIELDS
from .._misc import (
    commit,
    keep_partial,
    make_folders,
    register_partial,
    remove_partial,
    set_interrupt_note,
    whole_file,
    write_json,
)
from .._misc import progress as progress_bar
from .._units import si_label
from .._version import __version__
from .engine import Engine, evaluate_samples, sample_table
from .plots import plot_all
from .spec import FIELDS, OUTPUTS, Spec, display_kind
from .statistics import McSummary, format_summary, summarize_samples
from .tables import SUMMARY_COLUMNS, summary_rows, write_summary_csv


@dataclass(frozen=True)
class McResult:
    """A finished Monte Carlo run.

    ``summary``: the ``McSummary`` written to summary.json, in the spec's display units
    (``summary.units``, e.g. 'imperial': each output's ``OutputSummary.unit``, e.g. psi;
    ``summary_dataframe()`` is its table with a ``unit`` column); ``samples``: the sample
    table (pandas DataFrame, one row per sample: inputs, ``prop_*``, outputs, diagnostics)
    in SI throughout, as samples.parquet (e.g. ``peak_stress_total`` in Pa); ``units``:
    column -> its SI unit ('' for dimensionless ones), also in ``samples.attrs['units']``;
    ``to_dataframe()`` is the sample table with the SI unit in each column's name;
    ``out_dir``: the run folder (None for a run in memory, ``run_mc(spec, n)``); ``files``:
    the files written there (manifest.json, samples.parquet, summary.json and the
    figures; none in memory)."""

    summary: McSummary
    samples: Any
    out_dir: Path | None
    files: tuple[Path, ...]
    units: dict[str, str] = field(default_factory=dict)

    def __repr__(self) -> str:
        # short: not the whole sample table
        where = "in memory" if self.out_dir is None else f"in {str(self.out_dir)!r}"
        return (
            f"McResult({len(self.samples)} samples {where}, {len(self.files)} files; "
            f".summary [{self.summary.units} units], .samples [SI, .units])"
        )

    def to_json(self) -> dict[str, Any]:
        """The content of summary.json."""
        return self.summary.to_json()

    def to_dataframe(self) -> Any:
        """A copy of ``samples`` (SI) whose columns carry their unit in the name, as
        ``Response.to_dataframe`` does: ``peak_stress_total_Pa``, ``prop_A_m2``,
        ``t_peak_stress_s``, ``amplitude_m_per_s2``; dimensionless columns keep their
        names."""
        return self.samples.rename(
            columns={k: f"{k}_{_suffix(u)}" for k, u in self.units.items() if u and u != "G"}
        )

    def summary_dataframe(self) -> Any:
        """The summary's statistics as a pandas DataFrame, the rows and columns of
        summary.csv (``SUMMARY_COLUMNS``): one row per output in its display unit (the
        ``unit`` column: psi where the spec's units are imperial), then the exceedance
        rows."""
        import pandas as pd

        rows = summary_rows(self.summary)
        return pd.DataFrame([{c: r.get(c) for c in SUMMARY_COLUMNS} for r in rows])


def _suffix(unit: str) -> str:
    """An SI unit label as a column-name suffix: 'm^2' -> 'm2', 'm/s^2' -> 'm_per_s2'."""
    return unit.replace("^", "").replace("/", "_per_").replace("*", "_").replace(" ", "_")


def _write_parquet(path: Path, df) -> None:
    with whole_file(path) as fh:
        df.to_parquet(fh, index=False)


# What run_mc leaves in a folder before its manifest lists a chunk (chunk files the manifest
# never listed, a kill's temporary files): such a folder starts afresh.
_CHUNK = re.compile(r"chunk-\d{5}\.parquet")
# The temporary names of whole_file and of the final files' staging folder: what a kill
# (SIGKILL, a power cut) can leave; swept when the run folder is opened.
_LEFTOVER = re.compile(r"\..+\.(tmp|partial|removing)-\w+")


def _sweep_leftovers(out_dir: Path) -> None:
    for folder in (out_dir, out_dir / "chunks"):
        if folder.is_dir():
            for p in folder.iterdir():
                if _LEFTOVER.fullmatch(p.name):
                    if p.is_dir():
                        shutil.rmtree(p, ignore_errors=True)
                    else:
                        p.unlink(missing_ok=True)


def _setting(model: dict[str, Any], key: str) -> str:
    # summary.json lists some settings only when set (so old specs keep their digest)
    return repr(model[key]) if key in model else "unset (the default)"


def _prepare_out(
    out_dir: Path, resume: bool, expect: dict[str, Any], model: dict[str, Any]
) -> tuple[dict, list[Path]]:
    """Open (or create) the run folder. Returns the manifest (the existing run's when it has
    finished chunks and ``resume``, else a fresh one) and the paths made for this run,
    registered as partial until the first chunk is listed (an interrupt before then leaves
    nothing)."""
    man_path = out_dir / "manifest.json"
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--out {str(out_dir)!r} exists and is not a folder")
    here = Path.cwd().resolve()
    if out_dir.resolve() in (here, *here.parents):
        raise OutputError(
            f"--out {str(out_dir)!r} is the current folder or above it; name a new folder"
        )
    fresh = {**expect, "chunks": {}, "complete": False}
    if man_path.exists():
        try:
            man = json.loads(man_path.read_text())
        except (OSError, ValueError) as e:
            raise OutputError(f"--out {str(out_dir)!r}: unreadable manifest.json ({e})") from None
        listed = {"chunks": dict(man.get("chunks", {}))}
        done = len(_done_chunks(out_dir, listed, int(man.get("n_chunks", 0))))
        if done == 0:  # interrupted before its first chunk: nothing to keep
            _sweep_leftovers(out_dir)
            return fresh, []
        if not resume:
            raise OutputError(
                f"--out {str(out_dir)!r} already holds a Monte Carlo run "
                f"({done} of {man.get('n_chunks', '?')} chunks done); "
                "pass resume=True to continue it (the command line's --resume), or choose "
                "a new folder"
            )
        before = (man.get("spec") or {}).get("model")  # the run's [model], as listed
        if man.get("spec_sha256") != expect["spec_sha256"] and isinstance(before, dict):
            changed = [k for k in sorted(set(before) | set(model)) if before.get(k) != model.get(k)]
            if changed:
                shown = "; ".join(
                    f"{k}: was {_setting(before, k)}, now {_setting(model, k)}" for k in changed
                )
                raise OutputError(
                    f"--resume: {str(out_dir)!r} was started with other [model] settings "
                    f"({shown}; set by the spec's [model], --accuracy or --stepping); rerun "
                    "with the same settings or choose a new folder"
                )
        for key, value in expect.items():
            if man.get(key) != value:
                what = {
                    "spec_sha256": "spec",
                    "sampler": "sampler (--sobol)",
                    "n_chunks": "--n / --chunk",
                }.get(key, f"--{key}")
                raise OutputError(
                    f"--resume: {str(out_dir)!r} was started with a different {what} "
                    f"({man.get(key)!r}, now {value!r}); rerun with the same settings or "
                    "choose a new folder"
                )
        _sweep_leftovers(out_dir)
        return man, []
    if out_dir.exists():
        _sweep_leftovers(out_dir)
        chunks = out_dir / "chunks"
        foreign = sorted(p.name for p in out_dir.iterdir() if p.name != "chunks")
        if chunks.exists():
            if chunks.is_dir():
                foreign += sorted(
                    f"chunks/{p.name}" for p in chunks.iterdir() if not _CHUNK.fullmatch(p.name)
                )
            else:
                foreign.append("chunks")
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise OutputError(
                f"--out {str(out_dir)!r} holds files but no manifest.json, so no Monte Carlo "
                f"run of spinejax ({shown}); choose a new folder or empty it"
            )
    made: list[Path] = []  # deepest first, as they are removed
    try:
        made = make_folders(out_dir)
        if made:  # this run's folder: all of it goes if no chunk is finished
            register_partial(out_dir, "tree")
        made = make_folders(out_dir / "chunks") + made
    except OSError as e:
        remove_partial(*made)
        raise OutputError(f"--out {str(out_dir)!r}: cannot create it ({e.strerror or e})") from None
    return fresh, made


def _rows(i: int, chunk: int, n: int) -> tuple[int, int]:
    return i * chunk, min((i + 1) * chunk, n)


def _done_chunks(out_dir: Path, man: dict, n_chunks: int) -> set[int]:
    done = set()
    for key, c in list(man.get("chunks", {}).items()):
        if (out_dir / c["file"]).is_file() and int(key) < n_chunks:
            done.add(int(key))
        else:
            man["chunks"].pop(key)
    return done


def _previous_timings(out_dir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((out_dir / "summary.json").read_text())["compute_seconds"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def column_units(spec: Spec) -> dict[str, str]:
    """SI unit of every column of the sample table ('' for dimensionless ones)."""
    u = {"sample": "", **{i.name: i.unit_si for i in spec.inputs}}
    for f in FIELDS:
        kind = PROPERTY_FIELDS[f][0]
        u[f"prop_{f}"] = si_label(display_kind(kind)) if kind != "dimensionless" else ""
    u.update({k: si_label(kind) for k, (kind, _) in OUTPUTS.items()})
    u.update(
        {
            "amplitude": "m/s^2",
            "time_scale": "",
            "t_invalid": "s",
            "window_end": "s",
            "load_ratio": "",
            "t_peak_stress": "s",
            "censored": "",
            "censored_reason": "",
        }
    )
    return u


def run_mc(
    spec: Spec,
    n: int,
    out_dir: str | Path | None = None,
    *,
    seed: int = 0,
    sobol: bool = False,
    chunk: int = 256,
    resume: bool = False,
    progress: bool = True,
    figures: bool = True,
    stop_after: int | None = None,
    devices=None,
    echo=None,
) -> McResult | None:
    """Monte Carlo of ``spec`` with ``n`` samples, in memory or into the folder ``out_dir``.

    ``out_dir=None`` (the default) runs in memory: the same samples and the same summary,
    nothing written (no folder, no chunks, no figures; ``resume`` and ``stop_after`` need a
    folder), and the ``McResult`` has ``out_dir`` None and no files.

    Draws the samples (seeded; plain or scrambled Sobol with ``sobol``), evaluates them
    ``chunk`` at a time on every device (``Engine``), writes each chunk to
    chunks/chunk-NNNNN.parquet and lists it in manifest.json, so a stopped run continues
    with ``resume=True`` (same spec, n, seed, sampler and chunk). When every chunk is done
    it writes samples.parquet, summary.json, summary.csv (``write_summary_csv``) and
    (``figures``) histograms.png, ecdf.png and scatter.png, prints ``format_summary`` to
    ``echo`` when given, and returns the
    ``McResult``. Failed solves and invalid samples are kept and counted, never dropped.

    ``stop_after``: stop (return None) after that many chunks have been computed in this
    call, as if the run had been killed (a test hook). Non-lead processes of a multi-host
    run return None.
    """
    import pandas as pd

    if not (isinstance(n, int | np.integer) and not isinstance(n, bool) and n >= 2):
        raise OptionError(f"--n: got {n!r}, expected at least 2 samples")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise OptionError(f"--chunk: got {chunk!r}, expected a positive integer")
    if spec.dim == 0:
        raise SpecError(
            f"{spec.source}: no uncertain inputs (no distribution in [properties], [forcing] or "
            "[failure]): nothing to sample; use spinejax simulate for one run"
        )
    units = column_units(spec)
    if out_dir is None:
        if resume or stop_after is not None:
            what = "resume=True" if resume else "stop_after"
            raise OptionError(f"{what}: a run in memory keeps no chunks; pass out_dir, a folder")
        return _run_in_memory(
            spec,
            int(n),
            seed=seed,
            sobol=sobol,
            chunk=chunk,
            progress=progress,
            devices=devices,
            echo=echo,
            units=units,
        )
    out_dir = Path(out_dir)
    lead = jax.process_index() == 0
    n_chunks = -(-n // chunk)
    expect: dict[str, Any] = {
        "spec_sha256": spec.digest(),
        "n": int(n),
        "seed": int(seed),
        "sampler": "sobol" if sobol else "random",
        "chunk": int(chunk),
        "n_chunks": n_chunks,
    }
    man: dict[str, Any] = {"chunks": {}}
    provisional: list[Path] = []  # removed in this order if no chunk is finished
    done: set[int] = set()
    if lead:
        with commit():  # the folder made and the note that says what it holds, together
            man, provisional = _prepare_out(out_dir, resume, expect, spec.model.as_dict())
            done = _done_chunks(out_dir, man, n_chunks)
            set_interrupt_note(_kept_note(out_dir, len(done), n_chunks))
    try:  # until a chunk is listed, an exception removes what this call made
        man.setdefault("spec", spec.canonical())
        man.setdefault("spec_source", spec.source)
        man.setdefault("columns_units", column_units(spec))
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            mask = np.zeros(n_chunks, np.int32)
            mask[sorted(done)] = 1
            mask = np.asarray(multihost_utils.broadcast_one_to_all(mask))
            done = {int(i) for i in np.flatnonzero(mask)}
        x = spec.transform(spec.sample_unit(int(n), seed=seed, sobol=sobol))
        engine = Engine(spec.model, devices)
        t0 = time.time()
        computed = 0
        initial = sum(_rows(i, chunk, n)[1] - _rows(i, chunk, n)[0] for i in done)
        with progress_bar(
            n, desc="spinejax mc", enabled=progress and lead, initial=initial, unit="sample"
        ) as bar:
            for i in range(n_chunks):
                if i in done:
                    continue
                if stop_after is not None and computed >= stop_after:
                    keep_partial(*provisional)
                    return None
                a, b = _rows(i, chunk, n)
                tc = time.time()
                out = evaluate_samples(spec, x[a:b], engine=engine, pad_to=chunk)
                df = sample_table(spec, x[a:b], out, start=a)
                if lead:
                    name = f"chunks/chunk-{i:05d}.parquet"
                    _write_parquet(out_dir / name, df)
                    man["chunks"][str(i)] = {
                        "rows": [a, b],
                        "file": name,
                        "seconds": round(time.time() - tc, 3),
                    }
                    man["devices"] = engine.info()
                    done.add(i)
                    with commit():  # listed, kept and said together
                        write_json(out_dir / "manifest.json", man)
                        keep_partial(*provisional)
                        set_interrupt_note(_kept_note(out_dir, len(done), n_chunks))
                    provisional = []
                computed += 1
                bar.update(b - a)
    except BaseException:
        remove_partial(*provisional)
        raise
    if not lead:
        return None
    df = pd.concat(
        [pd.read_parquet(out_dir / man["chunks"][str(i)]["file"]) for i in range(n_chunks)],
        ignore_index=True,
    )
    meta = {
        "n": int(n),
        "seed": int(seed),
        "sampler": expect["sampler"],
        "chunk": int(chunk),
        "devices": engine.info(),
        "compute_seconds": {
            "this_call": round(time.time() - t0, 3),
            "all_chunks": round(sum(c["seconds"] for c in man["chunks"].values()), 3),
        },
    }
    if computed == 0 and man.get("complete"):  # a no-op resume keeps the run's timings
        meta["compute_seconds"] = _previous_timings(out_dir) or meta["compute_seconds"]
    summary = summarize_samples(spec, df, meta=meta, version=__version__)
    was_complete = bool(man.get("complete"))
    set_interrupt_note(
        f"the run in {str(out_dir)!r} is complete; its summary is the one written before"
        if was_complete
        else f"all {n_chunks} chunks are finished in {str(out_dir)!r} but not yet summarized: "
        "rerun the same command with --resume to write the summary (nothing is recomputed)"
    )
    # the final files are made in a folder of their own and moved in together, so the
    # folder never holds a summary of some other call
    with commit():
        stage = Path(tempfile.mkdtemp(prefix=".final.partial-", dir=out_dir))
        register_partial(stage, "tree")
    try:
        _write_parquet(stage / "samples.parquet", df)
        write_json(stage / "summary.json", summary.to_json())
        write_summary_csv(stage / "summary.csv", summary)
        names = ["manifest.json", "samples.parquet", "summary.json", "summary.csv"]
        if figures:
            names += [p.name for p in plot_all(spec, df, summary, stage)]
        man["complete"] = True
        write_json(stage / "manifest.json", man)
        with commit():
            for name in names[1:] + names[:1]:  # the manifest says complete last
                os.replace(stage / name, out_dir / name)
            shutil.rmtree(stage, ignore_errors=True)  # empty now
            keep_partial(stage)
            set_interrupt_note(f"the run in {str(out_dir)!r} is complete")
    except BaseException:
        remove_partial(stage)
        raise
    files = [out_dir / name for name in names]
    if echo is not None:
        echo.write(format_summary(summary) + "\n")
    df.attrs["units"] = dict(units)
    return McResult(summary=summary, samples=df, out_dir=out_dir, files=tuple(files), units=units)


def _run_in_memory(
    spec: Spec,
    n: int,
    *,
    seed: int,
    sobol: bool,
    chunk: int,
    progress: bool,
    devices,
    echo,
    units: dict[str, str],
) -> McResult:
    """``run_mc`` without a folder: the same draws, chunks and summary, kept in memory."""
    import pandas as pd

    x = spec.transform(spec.sample_unit(n, seed=seed, sobol=sobol))
    engine = Engine(spec.model, devices)
    t0 = time.time()
    frames = []
    with progress_bar(n, desc="spinejax mc", enabled=progress, unit="sample") as bar:
        for i in range(-(-n // chunk)):
            a, b = _rows(i, chunk, n)
            out = evaluate_samples(spec, x[a:b], engine=engine, pad_to=chunk)
            frames.append(sample_table(spec, x[a:b], out, start=a))
            bar.update(b - a)
    df = pd.concat(frames, ignore_index=True)
    seconds = round(time.time() - t0, 3)
    meta = {
        "n": n,
        "seed": int(seed),
        "sampler": "sobol" if sobol else "random",
        "chunk": int(chunk),
        "devices": engine.info(),
        "compute_seconds": {"this_call": seconds, "all_chunks": seconds},
    }
    summary = summarize_samples(spec, df, meta=meta, version=__version__)
    if echo is not None:
        echo.write(format_summary(summary) + "\n")
    df.attrs["units"] = dict(units)
    return McResult(summary=summary, samples=df, out_dir=None, files=(), units=units)


def _kept_note(out_dir: Path, done: int, n_chunks: int) -> str:
    """The interrupt note of a run with ``done`` of ``n_chunks`` chunks listed."""
    if not done:  # the folder made for the run is removed with it
        return "no chunk had finished, so nothing was written: the same command starts afresh"
    return (
        f"{done} of {n_chunks} chunks are finished and kept in {str(out_dir)!r}: rerun the same "
        "command with --resume to continue"
    )
