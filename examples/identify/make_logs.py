"""Write the example logs of ``ehsd identify`` (run from the repository's root).

A test rig's drive that differs from the nominal one of ``rig.toml`` (the paper's): its
oil is softer (bulk modulus × 0.7), its servo valve slower (natural frequency × 0.8) and
its load heavier (mass × 1.3).  The closed loop with the link of ``rig.toml`` is
simulated by ehsd's nonlinear physical model and logged at 1 kHz as a data logger would:
the position by a 1 µm encoder with 1 µm of noise, the valve current with 1 mA of noise.

- ``steps.csv``: a 0.2 V step at 0.1 s (the identification experiment);
- ``step-down.csv``: a −0.4 V step from another position (the validation experiment);
- ``bode.csv``: a frequency-response analyser's measurement of the same loop, 0.5–100 Hz,
  40 lines a decade: the linearisation of the rig's drive at rest (the analyser's small
  sine), its magnitude and phase scattered as an H1 estimate of 20 averages with the
  coherence written beside them (falling where the response is small).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ehsd
from ehsd.compute.nonlinear import nonlinear_step
from ehsd.model.physical_presets import physical_preset

HERE = Path(__file__).parent
RATE = 1000.0  # Hz
QUANTUM = 1e-6  # m, the encoder's resolution


def true_drive():  # type: ignore[no-untyped-def]
    """The rig's drive (the docstring's changes to the paper's physical drive)."""
    p = physical_preset("paper")
    return p.replace(beta_e=0.7 * p.beta_e, f_v=0.8 * p.f_v, m=1.3 * p.m)


def write(name: str, step: float, y_start: float | None, seconds: float, seed: int) -> None:
    """Simulate a step of ``step`` volts after 0.1 s at rest and write the log."""
    link = ehsd.load_config(HERE / "rig.toml").link
    samples = round(seconds * RATE) + 1
    _, response = nonlinear_step(
        true_drive(), link, step, t_end=seconds, samples=samples, y_start=y_start
    )
    assert response is not None
    rng = np.random.default_rng(seed)
    delay = round(0.1 * RATE)
    t = np.arange(samples + delay) / RATE
    y = np.concatenate([np.full(delay, response.state("y")[0][0]), response.state("y")[0]])
    i = np.concatenate([np.zeros(delay), response.state("i")[0]])
    u = np.where(t >= t[delay], step, 0.0)
    y = QUANTUM * np.round((y + 1e-6 * rng.standard_normal(y.size)) / QUANTUM)
    i = i + 1e-3 * rng.standard_normal(i.size)
    header = f"# {name}: {step:+g} V step of the test rig's drive at {RATE:g} Hz (make_logs.py)\n"
    rows = "\n".join(
        f"{1e3 * a:.3f},{b:.4f},{1e3 * c:.3f},{1e3 * d:.3f}" for a, b, c, d in zip(t, u, y, i)
    )
    (HERE / name).write_text(header + "t [ms],u [V],y [mm],i [mA]\n" + rows + "\n")


def write_bode(name: str, seed: int) -> None:
    """The analyser's file (see the module's description)."""
    from ehsd.model.derivation import derive

    link = ehsd.load_config(HERE / "rig.toml").link
    f = np.logspace(np.log10(0.5), 2, 93)
    H = np.asarray(ehsd.closed_loop_response(derive(true_drive()).drive, link, 2 * np.pi * f))
    H = H.ravel()
    level = np.abs(H) / np.abs(H[0])
    coherence = np.maximum(level**2 / (level**2 + 1e-5), 0.02)  # the analyser's noise floor
    rng = np.random.default_rng(seed)
    sd = np.sqrt((1 - coherence) / (2 * 20 * coherence))  # of an H1 estimate's log|H|, phase
    H = H * np.exp(sd * rng.standard_normal(f.size) + 1j * sd * rng.standard_normal(f.size))
    header = f"# {name}: the rig's frequency response, position over command (make_logs.py)\n"
    rows = "\n".join(
        f"{a:.4f},{20 * np.log10(abs(h)):.4f},{np.degrees(np.angle(h)):.3f},{c:.5f}"
        for a, h, c in zip(f, H, coherence)
    )
    text = header + "f [Hz],mag [dB],phase [deg],coherence\n" + rows + "\n"
    (HERE / name).write_text(text)


if __name__ == "__main__":
    write("steps.csv", 0.2, None, 1.4, seed=1)
    write("step-down.csv", -0.4, 0.2, 1.4, seed=2)
    write_bode("bode.csv", seed=3)
