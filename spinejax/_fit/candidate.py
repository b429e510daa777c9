"""One candidate measurement of an experiment design (``Candidate``): a scalar observable, or a
time-history channel under a pulse sampled over a window at a rate, with its noise."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._errors import CampaignError
from .._inputs.forcing import Pulse
from .._observables import OBSERVABLES
from .._outputs.response import CHANNELS
from .._units import si_label, user_value
from .problem import ScalarData, SeriesData

# the unit kind a channel's sigma converts to (pint has no kind for N*m: done by hand)
_SIGMA_KIND = {"stress": "pressure", "accel": "acceleration", "rad": "dimensionless"}


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One candidate measurement.

    A scalar: ``observable`` (a key of ``OBSERVABLES``) with noise ``sigma``.
    A time history: ``channel`` (a key of ``CHANNELS``) under ``pulse`` (shape, G level,
    duration), sampled at ``rate`` over ``window`` = (t0, t1) (t0, t0 + 1/rate, ... up to
    t1), each sample with noise ``sigma``. ``sigma``, ``window`` and ``rate`` follow the
    API's unit rule (``sigma="2 ft/s"``, ``window=("0 ms", "30 ms")``, ``rate="2 kHz"``, or
    arrays in SI; a bare Python number is refused for a dimensional value) and are stored
    in SI. ``sigma_text``: the sigma as written (the table shows it; default: ``sigma`` if
    it was a string); ``specimen``: in a design over several specimens (``Design.specimens``)
    the one it would be measured on. Bad values raise ``CampaignError``."""

    id: str
    sigma: float
    observable: str | None = None
    channel: str | None = None
    pulse: Pulse | None = None
    window: tuple[Any, Any] = (0.0, np.float64(0.04))
    rate: Any = np.float64(1000.0)
    sigma_text: str = ""
    specimen: str = ""

    def __post_init__(self):
        where = f"candidate {self.id!r}"
        if (self.observable is None) == (self.channel is None):
            raise CampaignError(f"{where}: give an observable (scalar) or a channel (series)")
        self._to_si(where)
        if self.observable is not None and self.observable not in OBSERVABLES:
            raise CampaignError(
                f"{where}: unknown observable {self.observable!r}; expected one of "
                f"{sorted(OBSERVABLES)}"
            )
        if self.channel is not None:
            if self.channel not in CHANNELS:
                raise CampaignError(
                    f"{where}: unknown channel {self.channel!r}; expected one of {sorted(CHANNELS)}"
                )
            if self.pulse is None:
                raise CampaignError(f"{where}: a time-history candidate needs a pulse")
            t0, t1 = self.window
            if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 < t1):
                raise CampaignError(f"{where}: window {self.window} s: expected 0 <= t0 < t1")
            if not (math.isfinite(self.rate) and self.rate > 0):
                raise CampaignError(f"{where}: rate {self.rate} Hz: expected a positive rate")
            if self.n_data < 2:
                raise CampaignError(
                    f"{where}: the window holds {self.n_data} sample; expected >= 2"
                )
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise CampaignError(f"{where}: sigma = {self.sigma} must be > 0")

    def _to_si(self, where: str) -> None:
        """The values in SI by the unit rule (``user_value``), stored as NumPy floats, which
        pass the rule again (``dataclasses.replace``)."""
        if isinstance(self.sigma, str) and not self.sigma_text:
            object.__setattr__(self, "sigma_text", self.sigma)
        if self.observable in OBSERVABLES:
            kind = OBSERVABLES[str(self.observable)][0]
        elif self.channel in CHANNELS:
            kind = CHANNELS[str(self.channel)][0]
        else:
            return  # the checks below name the unknown observable or channel
        si = np.float64(user_value(self.sigma, f"{where}.sigma", kind))
        window = tuple(np.float64(user_value(t, f"{where}.window", "time")) for t in self.window)
        rate = np.float64(user_value(self.rate, f"{where}.rate", "frequency"))
        for name, v in (("sigma", si), ("window", window), ("rate", rate)):
            object.__setattr__(self, name, v)

    @property
    def kind(self) -> str:
        """'scalar' or 'series'."""
        return "scalar" if self.observable is not None else "series"

    @property
    def n_data(self) -> int:
        """Number of data: 1 for a scalar, the samples of the window for a series."""
        if self.kind == "scalar":
            return 1
        t0, t1 = self.window
        return int(math.floor((t1 - t0) * self.rate + 1e-9)) + 1

    @property
    def times(self) -> np.ndarray:
        """The sample times [s], shape (n_data,) (a series only)."""
        return self.window[0] + np.arange(self.n_data) / self.rate

    def shown_sigma(self) -> str:
        """sigma as written, or in SI with its unit."""
        if self.sigma_text:
            return self.sigma_text
        if self.observable is not None:
            unit = OBSERVABLES[self.observable][1]
        else:
            kind = CHANNELS[str(self.channel)][0]
            unit = "N m" if kind in ("moment", "energy") else si_label(_SIGMA_KIND.get(kind, kind))
        return f"{self.sigma:.4g} {unit}".strip()

    def describe(self) -> str:
        """``'wave_speed'`` or ``'midspan_deflection, half-sine:30 at 10 G, 0-30 ms at 2
        kHz'``."""
        if self.observable is not None:
            return self.observable
        assert self.pulse is not None and self.channel is not None
        t0, t1 = self.window
        rate = f"{self.rate / 1e3:g} kHz" if self.rate >= 1e3 else f"{self.rate:g} Hz"
        return (
            f"{self.channel}, {self.pulse.describe()} at {float(self.pulse.peak_G):g} G, "
            f"{t0 * 1e3:g}-{t1 * 1e3:g} ms at {rate}"
        )

    def data(self) -> ScalarData | SeriesData:
        """The measurement as fit data (``ScalarData`` / ``SeriesData``; the values are
        placeholders, 0: a design only needs the model's predictions and sigma)."""
        if self.observable is not None:
            return ScalarData(
                id=self.id, observable=self.observable, value=0.0, sigma=np.float64(self.sigma)
            )
        assert self.pulse is not None and self.channel is not None
        return SeriesData(
            id=self.id,
            pulse=self.pulse,
            times=self.times,
            channels={self.channel: np.zeros(self.n_data)},
            sigmas={self.channel: np.float64(self.sigma)},
        )
