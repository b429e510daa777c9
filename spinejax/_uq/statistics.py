"""Statistics of a Monte Carlo sample: means, spreads and quantiles with their Monte Carlo
errors, binomial intervals, rank correlations, and the typed summary of a run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import diffrax as dfx
import numpy as np

from .._misc import to_document
from .._outputs.response import SLOPE_LIMIT, STRAIN_LIMIT
from .._units import display_unit, si_label
from .spec import DEFAULT_QUANTILES, OUTPUTS, Spec

# Strength unit kind -> the display kind of the output it is compared with.
_KIND_OF = {"pressure": "stress", "force": "force", "length": "length"}


def _z(conf: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(0.5 + conf / 2))


def wilson_interval(k: int, n: int, conf: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n at confidence ``conf``."""
    if n <= 0:
        return (0.0, 1.0)
    z = _z(conf)
    p = k / n
    den = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def quantile_ci(x_sorted: np.ndarray, p: float, conf: float = 0.95) -> tuple[float, float, bool]:
    """Distribution-free CI of the p-quantile from order statistics (binomial, normal
    approximation); the flag says a bound hit the sample's extreme."""
    n = len(x_sorted)
    z = _z(conf)
    half = z * math.sqrt(n * p * (1 - p))
    lo = int(math.floor(n * p - half)) - 1
    hi = int(math.ceil(n * p + half))
    clipped = lo < 0 or hi > n - 1
    lo, hi = max(lo, 0), min(hi, n - 1)
    return float(x_sorted[lo]), float(x_sorted[hi]), clipped


def sample_statistics(
    x: np.ndarray, quantiles=DEFAULT_QUANTILES, conf: float = 0.95
) -> dict[str, Any]:
    """Mean, std and quantiles of the sample ``x`` (n,) with their Monte Carlo standard
    errors and CIs, as written to summary.json (keys n, mean, mean_se, mean_ci, std,
    std_se, min, max, quantiles {q05: {p, value, se, ci}, ...}, confidence).

    SE of the mean s/sqrt(n); of the std from the sample kurtosis,
    se(s^2) = sqrt((m4 - s^4 (n-3)/(n-1)) / n), se(s) = se(s^2) / (2 s); quantiles by
    linear interpolation, CIs from order statistics, se = CI width / (2 z). These are the
    i.i.d. formulas: conservative for Sobol (QMC) samples.
    """
    x = np.asarray(x, dtype=float)
    n = int(x.size)
    if n < 2:
        return {"n": n, "note": "fewer than 2 samples: no statistics"}
    xs = np.sort(x)
    mean = float(x.mean())
    sd = float(x.std(ddof=1))
    m4 = float(np.mean((x - mean) ** 4))
    var_se = math.sqrt(max(m4 - sd**4 * (n - 3) / (n - 1), 0.0) / n)
    z = _z(conf)
    qs = {}
    for p in quantiles:
        lo, hi, clipped = quantile_ci(xs, p, conf)
        qs[f"q{round(p * 100):02d}"] = {
            "p": p,
            "value": float(np.quantile(x, p)),
            "se": (hi - lo) / (2 * z),
            "ci": [lo, hi],
            **({"ci_clipped_at_sample_extreme": True} if clipped else {}),
        }
    return {
        "n": n,
        "mean": mean,
        "mean_se": sd / math.sqrt(n),
        "mean_ci": [mean - z * sd / math.sqrt(n), mean + z * sd / math.sqrt(n)],
        "std": sd,
        "std_se": var_se / (2 * sd) if sd > 0 else 0.0,
        "min": float(xs[0]),
        "max": float(xs[-1]),
        "quantiles": qs,
        "confidence": conf,
    }


def scale_statistics(st: dict[str, Any], factor: float) -> dict[str, Any]:
    """``sample_statistics`` output with every value multiplied by ``factor`` (a unit)."""
    if "mean" not in st:
        return st
    out = dict(st)
    for k in ("mean", "mean_se", "std", "std_se", "min", "max"):
        out[k] = st[k] * factor
    out["mean_ci"] = [v * factor for v in st["mean_ci"]]
    out["quantiles"] = {
        q: {
            **v,
            "value": v["value"] * factor,
            "se": v["se"] * factor,
            "ci": [c * factor for c in v["ci"]],
        }
        for q, v in st["quantiles"].items()
    }
    return out


def _failure_reasons(df) -> dict[str, int]:
    names = {int(item._value): name for name, item in dfx.RESULTS._name_to_item.items()}
    bad = df[~df["ok"]]
    out: dict[str, int] = {}
    for code in bad["result"]:
        reason = "non_finite" if int(code) == 0 else names.get(int(code), f"diffrax_{code}")
        out[reason] = out.get(reason, 0) + 1
    return out


def rank_correlations(spec: Spec, df) -> dict[str, dict[str, float | None]]:
    """Spearman rank correlation of every output with every uncertain input (a cheap global
    ranking, from the Monte Carlo samples themselves); None where undefined."""
    from scipy.stats import spearmanr

    out = {}
    for name in spec.outputs:
        y = df[name].to_numpy(float)
        row: dict[str, float | None] = {}
        for inp in spec.names:
            if inp == "strength":  # compared with the output, not an input of the model
                continue
            x = df[inp].to_numpy(float)
            good = np.isfinite(y)
            if good.sum() < 3 or np.ptp(x[good]) == 0 or np.ptp(y[good]) == 0:
                row[inp] = None
            else:
                row[inp] = float(np.asarray(spearmanr(x[good], y[good]))[0])
        out[name] = row
    return out


# ---- the typed summary -------------------------------------------------------------------


@dataclass(frozen=True)
class OutputSummary:
    """One output's statistics over the successful samples.

    ``stats_si``/``stats``: ``sample_statistics`` in SI and in the display ``unit``
    (value_si * ``si_to_unit``); ``valid_only``: the same (display unit) over the samples
    valid throughout; ``non_finite_among_ok``: successful samples with a non-finite value;
    ``censored``: successful samples whose peak is right-censored (still rising at the end
    of its window, the validity exit or the run's end: the true peak is larger; see
    ``peak_outputs``).
    """

    description: str
    unit_si: str
    unit: str
    si_to_unit: float
    stats_si: dict[str, Any]
    stats: dict[str, Any]
    valid_only: dict[str, Any]
    non_finite_among_ok: int = 0
    censored: int = 0

    def to_json(self) -> dict[str, Any]:
        doc = to_document(self)
        if not self.non_finite_among_ok:  # listed only when there are any
            doc.pop("non_finite_among_ok")
        return doc


@dataclass(frozen=True)
class Exceedance:
    """P(output > strength): ``k`` of ``n`` successful samples, ``probability`` (None
    without successful samples) with its Wilson ``ci`` at ``confidence``; ``valid_only`` the
    same over the valid samples; ``strength`` as shown (fixed value or distribution).

    ``censored`` successful samples have a right-censored peak (``peak_outputs``): their
    true peak is above the one seen, so ``probability`` (exceedances seen) is a lower bound
    and counting every censored sample as exceeding gives the upper bound; ``lower`` and
    ``upper`` hold k, probability and the Wilson ci of each, ``headline`` the sentence the
    terminal and summary.json report (it says which bound it is)."""

    criterion: str
    strength: dict[str, Any]
    k: int
    n: int
    probability: float | None
    ci: tuple[float, float]
    confidence: float
    valid_only: dict[str, Any]
    method: str = "Wilson score interval"
    censored: int = 0
    lower: dict[str, Any] | None = field(default=None, metadata={"json": "lower_bound"})
    upper: dict[str, Any] | None = field(default=None, metadata={"json": "upper_bound"})

    @property
    def headline(self) -> str:
        """P(exceed) as reported: '= p' without censored peaks, '>= p (lower bound: ...)'
        with them, with the interval(s)."""
        p = self.probability
        if p is None:
            return "P(exceed): no successful samples"
        ci = f"95 % CI {self.ci[0]:.4g} to {self.ci[1]:.4g}"
        if not self.censored or self.upper is None:
            return f"P({self.criterion}) = {p:.4g} ({ci}, {self.k} of {self.n})"
        up = self.upper
        return (
            f"P({self.criterion}) >= {p:.4g} (lower bound: {self.censored} of {self.n} peaks "
            f"censored; {ci}, {self.k} of {self.n}); <= {up['probability']:.4g} (upper bound, "
            f"censored counted as exceeding; CI {up['ci'][0]:.4g} to {up['ci'][1]:.4g})"
        )

    def to_json(self) -> dict[str, Any]:
        reported = "lower bound" if self.censored else "estimate"
        return to_document(self, first={"headline": self.headline, "reported": reported})


@dataclass(frozen=True)
class McSummary:
    """What summary.json holds: the run's identity and settings (``meta``: n, seed,
    sampler, chunk, devices, compute_seconds), the counts of failed and invalid samples,
    every output's ``OutputSummary``, the ``Exceedance`` of the failure criterion (or None)
    and the rank correlations of outputs with inputs. ``to_json()`` is the file's content."""

    spinejax_version: str
    spec: dict[str, str]
    meta: dict[str, Any] = field(metadata={"json_flatten": True})
    units: str
    inputs: dict[str, dict[str, Any]]
    fixed_properties_si: dict[str, float]
    pulse: str
    gz: float | None
    model: dict[str, Any]
    counts: dict[str, Any]
    outputs: dict[str, OutputSummary]
    exceedance: Exceedance | None
    rank_correlations: dict[str, dict[str, float | None]]

    @property
    def title(self) -> str:
        return self.spec["title"]

    def to_json(self) -> dict[str, Any]:
        return to_document(self)


def _counts(spec: Spec, df, conf: float) -> dict[str, Any]:
    n = len(df)
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    slope = df["slope_exceeded"].to_numpy(bool) & ok
    strain = df["strain_exceeded"].to_numpy(bool) & ok
    n_ok = int(ok.sum())
    counts: dict[str, Any] = {
        "total": n,
        "ok": n_ok,
        "failed": n - n_ok,
        "failed_by_reason": _failure_reasons(df),
        "invalid": int((ok & ~valid).sum()),
        "invalid_by_reason": {
            "slope_only": int((slope & ~strain).sum()),
            "strain_only": int((strain & ~slope).sum()),
            "slope_and_strain": int((slope & strain).sum()),
        },
        "valid": int(valid.sum()),
        "limits": {"slope_rad": SLOPE_LIMIT, "strain": STRAIN_LIMIT},
        "note": (
            f"statistics are over the {n_ok} successful samples (ok); failed samples are "
            f"excluded and counted here. {int((ok & ~valid).sum())} of the successful samples "
            "left the model's validity range (slope or strain limit) within the window; "
            "'valid_only' repeats the statistics over the samples valid throughout."
        ),
    }
    if spec.model.peak_window == "valid":
        counts["note"] += (
            " Peaks are taken over each sample's valid part of the window (peak_window = 'valid')."
        )
    if "censored" in df:
        counts["censored"] = int((df["censored"].to_numpy(bool) & ok).sum())
    if n and not valid.any():
        counts["caveat"] = (
            "no sample stayed inside the validity range throughout (valid_only n = 0): every "
            "statistic includes peaks outside the theory or censored at the end of their window"
        )
    t_inv = df.loc[ok & ~valid, "t_invalid"].to_numpy(float)
    if t_inv.size >= 2:
        counts["t_invalid_ms"] = scale_statistics(sample_statistics(t_inv, conf=conf), 1e3)
    return counts


def _output_summary(spec: Spec, df, name: str, conf: float) -> OutputSummary:
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    kind, desc = OUTPUTS[name]
    label, factor = display_unit(kind, spec.units)
    x = df[name].to_numpy(float)
    finite = np.isfinite(x)
    st = sample_statistics(x[ok & finite], conf=conf)
    sv = valid & finite
    valid_only = (
        scale_statistics(sample_statistics(x[sv], conf=conf), factor)
        if sv.sum() >= 2
        else {"n": int(sv.sum()), "note": "fewer than 2 valid samples"}
    )
    return OutputSummary(
        description=desc,
        unit_si=si_label(kind),
        unit=label,
        si_to_unit=factor,
        stats_si=st,
        stats=scale_statistics(st, factor),
        valid_only=valid_only,
        non_finite_among_ok=int((ok & ~finite).sum()),
        censored=int((ok & _censored(df, name)).sum()),
    )


#: How every job that reports a sampled peak (mc, sensitivity) words its censoring.
CENSORING_NOTE = (
    "censored peaks (still rising at the end of their window: the validity exit, or the "
    "run's end; the true peak is larger, so statistics and sensitivities of these outputs "
    "describe where the window ends, not the peak)"
)


def censoring_caveat(df, outputs) -> str | None:
    """The one sentence on censored peaks of a sample table ``df`` (``sample_table``): for
    each of ``outputs`` with censored peaks among the successful samples, how many; None
    when there are none. The Monte Carlo summary and every sensitivity method state it
    alike."""
    ok = df["ok"].to_numpy(bool)
    counts = {k: int((ok & _censored(df, k)).sum()) for k in outputs}
    counts = {k: v for k, v in counts.items() if v}
    if not counts:
        return None
    n_ok = int(ok.sum())
    return f"{CENSORING_NOTE}: " + ", ".join(f"{k} {v} of {n_ok}" for k, v in counts.items())


def _censored(df, name: str) -> np.ndarray:
    col = f"censored_{name}"
    return df[col].to_numpy(bool) if col in df else np.zeros(len(df), bool)


def _bound(k: int, n: int, conf: float) -> dict[str, Any]:
    return {"k": k, "n": n, "probability": k / n if n else None, "ci": wilson_interval(k, n, conf)}


def _exceedance(spec: Spec, df, conf: float) -> Exceedance | None:
    if spec.failure is None:
        return None
    ok = df["ok"].to_numpy(bool)
    valid = df["valid"].to_numpy(bool)
    n_ok = int(ok.sum())
    e = df["exceeds"].to_numpy(bool)
    k = int((e & ok).sum())
    kv = int((e & valid).sum())
    nv = int(valid.sum())
    lov, hiv = wilson_interval(kv, nv, conf)
    label, factor = display_unit(_KIND_OF[spec.failure.kind], spec.units)
    if spec.failure.strength is not None:
        strength: dict[str, Any] = {"fixed": spec.failure.strength * factor, "unit": label}
    else:
        d = spec.input("strength").dist
        strength = {
            "distribution": d.describe(label, factor),
            "median": d.median() * factor,
            "unit": label,
        }
    cens = _censored(df, spec.failure.output) & ok
    k_up = int(((e | cens) & ok).sum())
    return Exceedance(
        criterion=f"{spec.failure.output} > strength",
        strength=strength,
        k=k,
        n=n_ok,
        probability=k / n_ok if n_ok else None,
        ci=wilson_interval(k, n_ok, conf),
        confidence=conf,
        valid_only={
            "k": kv,
            "n": nv,
            "probability": kv / nv if nv else None,
            "ci": [lov, hiv],
        },
        censored=int(cens.sum()),
        lower={
            **_bound(k, n_ok, conf),
            "rule": "censored peaks as seen (below the strength: not exceeding)",
        },
        upper={**_bound(k_up, n_ok, conf), "rule": "censored peaks counted as exceeding"},
    )


def _input_summary(spec: Spec, df) -> dict[str, Any]:
    out = {}
    for inp in spec.inputs:
        label, factor = inp.display_unit(spec.units)
        x = df[inp.name].to_numpy(float)
        out[inp.name] = {
            "distribution": inp.dist.describe(label, factor),
            "distribution_si": inp.dist.describe(inp.unit_si),
            "median": inp.dist.median() * factor,
            "unit": label,
            "sample_mean": float(x.mean()) * factor,
            "sample_std": float(x.std(ddof=1)) * factor if len(x) > 1 else None,
        }
    return out


def summarize_samples(
    spec: Spec, df, *, conf: float = 0.95, meta: dict | None = None, version: str = ""
) -> McSummary:
    """The summary of a finished sample table ``df`` (``sample_table`` rows): statistics
    over the successful samples, counts by reason, the exceedance probability."""
    ok = df["ok"].to_numpy(bool)
    return McSummary(
        spinejax_version=version,
        spec={"source": spec.source, "title": spec.title, "sha256": spec.digest()},
        meta=dict(meta or {}),
        units=spec.units,
        inputs=_input_summary(spec, df),
        fixed_properties_si=spec.fixed,
        pulse=spec.pulse_spec,
        gz=spec.gz,
        model={**spec.model.as_dict(), **({"window_note": n} if (n := spec.window_note) else {})},
        counts=_counts(spec, df, conf),
        outputs={name: _output_summary(spec, df, name, conf) for name in spec.outputs},
        exceedance=_exceedance(spec, df, conf),
        rank_correlations=rank_correlations(spec, df[ok]),
    )


def format_summary(summary: McSummary) -> str:
    """A short table of a Monte Carlo summary for the terminal."""
    c = summary.counts
    lines = [
        f"{summary.title}: {c['total']} samples ({summary.meta.get('sampler', '')}), "
        f"{c['ok']} ok, {c['failed']} failed, {c['invalid']} outside validity",
        f"{'output':<26}{'unit':>6}{'mean':>12}{'5 %':>12}{'50 %':>12}{'95 %':>12}",
    ]
    for name, e in summary.outputs.items():
        st = e.stats
        if "mean" not in st:
            lines.append(f"{name:<26}{e.unit:>6}  (no statistics: n = {st['n']})")
            continue
        q = st["quantiles"]
        lines.append(
            f"{name:<26}{e.unit:>6}{st['mean']:>12.5g}{q['q05']['value']:>12.5g}"
            f"{q['q50']['value']:>12.5g}{q['q95']['value']:>12.5g}"
        )
    if summary.model.get("window_note"):
        lines.append(f"NOTE: {summary.model['window_note']}")
    censored = {k: e.censored for k, e in summary.outputs.items() if e.censored}
    if censored:
        lines.append(
            f"{CENSORING_NOTE}: " + ", ".join(f"{k} {v} of {c['ok']}" for k, v in censored.items())
        )
    ex = summary.exceedance
    if ex:
        lines.append(ex.headline)
    if c["valid"] == 0:
        lines.append(
            f"caveat: no sample stayed inside the theory's validity range throughout "
            f"(valid_only n = 0 of {c['total']}): every statistic above includes peaks "
            "outside it or censored at the end of their window"
        )
    return "\n".join(lines)
