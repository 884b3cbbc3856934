"""The names, units and definitions of the ride metrics, shared by every report.

``roadenv simulate`` (:func:`roadenv.vehicle.simulate.ride_metrics`) and the evaluation
harness (:data:`roadenv.evaluation.rollout.METRICS`) report these quantities under these
names; each adds only what is its own (per-corner lists in one, episode counts in the
other).
"""

from __future__ import annotations

#: name -> (unit, definition).
RIDE_METRICS: dict[str, tuple[str, str]] = {
    "body_acc_weighted_rms": ("m/s^2", "RMS of the ISO 2631-1 Wk-weighted heave acceleration at the c.o.g."),
    "body_acc_rms": ("m/s^2", "RMS of the unweighted heave acceleration at the c.o.g."),
    "body_acc_max": ("m/s^2", "peak |heave acceleration| at the c.o.g."),
    "vdv": ("m/s^1.75", "vibration dose value of the weighted heave acceleration, (sum a_w^4 dt)^(1/4)"),
    "roll_rms": ("rad", "RMS roll angle"),
    "pitch_rms": ("rad", "RMS pitch angle"),
    "tire_force_rms": ("N", "RMS dynamic tyre force"),
    "tire_load_rel_rms": ("-", "RMS dynamic tyre load / static tyre load"),
    "tire_load_loss_max": ("-", "peak tyre-load loss: the largest drop of the tyre load below static, over static (1: the wheel lifts off)"),
    "deflection_rms": ("m", "RMS suspension deflection"),
    "deflection_max": ("m", "largest |suspension deflection|"),
    "lift_off_fraction": ("-", "share of samples with the dynamic tyre load at or below minus the static load"),
    "damper_power": ("W", "mean power dissipated by the four dampers"),
    "damper_energy": ("J", "energy dissipated by the four dampers"),
}  # fmt: skip


def metric_unit(name: str) -> str:
    """The unit of ride metric ``name`` (KeyError naming it if it is not one)."""
    return RIDE_METRICS[name][0]
