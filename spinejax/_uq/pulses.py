"""The pulse of a sample: the spec's pulse shape with the sample's peak and time scale."""

from __future__ import annotations

from .._errors import PulseError
from .._forcing import Constant, HalfSine, Pulse, Tabulated, Trapezoid, parse_pulse
from .._forcing import pulse_end_time as pulse_end_time


def unit_pulse(pulse_spec: str) -> Pulse:
    """The pulse of a spec's ``forcing.pulse`` string with a peak of 1 m/s^2."""
    return parse_pulse(pulse_spec, 1.0)


def scaled_pulse(pulse: Pulse, amplitude, scale) -> Pulse:
    """The pulse with peak ``amplitude`` [m/s^2] and its times multiplied by ``scale``
    (traceable: both may be JAX values)."""
    if isinstance(pulse, Constant):
        return Constant(amplitude=amplitude)
    if isinstance(pulse, HalfSine):
        return HalfSine(amplitude=amplitude, duration=pulse.duration * scale)
    if isinstance(pulse, Trapezoid):
        return Trapezoid(
            amplitude=amplitude,
            rise=pulse.rise * scale,
            plateau=pulse.plateau * scale,
            fall=pulse.fall * scale,
        )
    if isinstance(pulse, Tabulated):
        return Tabulated(
            amplitude=amplitude, times=pulse.times * scale, shape=pulse.shape, source=pulse.source
        )
    raise PulseError(f"unsupported pulse {type(pulse).__name__} for an uncertainty spec")
