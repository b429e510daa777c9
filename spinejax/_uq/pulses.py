"""The pulse of a sample: the spec's pulse shape with the sample's peak and time scale."""

from __future__ import annotations

from .._inputs.forcing import Pulse
from .._inputs.forcing import pulse_end_time as pulse_end_time
from .._inputs.pulses import parse_pulse


def unit_pulse(pulse_spec: str) -> Pulse:
    """The pulse of a spec's ``forcing.pulse`` string with a peak of 1 m/s^2."""
    return parse_pulse(pulse_spec, 1.0)


def scaled_pulse(pulse: Pulse, amplitude, scale) -> Pulse:
    """The pulse with peak ``amplitude`` [m/s^2] and its times multiplied by ``scale``
    (traceable: both may be JAX values): ``Pulse.rescaled``; a pulse kind without a time
    scale raises ``PulseError``."""
    return pulse.rescaled(amplitude, scale)
