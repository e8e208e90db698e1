"""Physical simulator of a worm-driven rotary axis with two encoders, for testing the detector.

Model (quasi-static, load side, angles in degrees):

* The motor follows the commanded trajectory; its angle seen at the load is w = motor_deg / ratio.
* The mesh transmits torque τ(δ) of the relative displacement δ = w − θ (θ the load angle):
  τ = k (δ − b/2) for δ > b/2, τ = k (δ + b/2) for δ < −b/2, and τ = 0 inside the dead band
  (b the backlash, k the torsional stiffness in N·m/deg).
* The load moves only when the mesh torque overcomes the external torque T_ext plus Coulomb
  friction T_f. Its inverse δ(τ) = τ/k + sign(τ)·b/2 gives the contact limits
  δ₊ = δ(T_ext + T_f) and δ₋ = δ(T_ext − T_f), so the load is a play (hysteresis) operator of w:
  θ_t = clip(θ_{t−1}, w_t − δ₊, w_t − δ₋). The band width δ₊ − δ₋ is the lost motion at a
  reversal: b + 2 T_f / k when friction dominates (|T_ext| < T_f), only 2 T_f / k when an
  unbalance holds the load on one flank (|T_ext| > T_f) — the backlash then hides.
* T_ext = U sin(w) (unbalance) + J α (load inertia at the commanded acceleration α) + cutting
  transients (random torque steps lasting seconds).
* The motor current is τ / torque_per_amp_nm plus noise (motor-side friction and inertia are not
  modelled). The load encoder reads θ plus Gaussian noise, quantised to encoder_quantum_deg; the
  motor encoder reads ratio·w plus noise, quantised to motor_quantum_deg.

Motion is a random mix of point-to-point moves (trapezoidal velocity), dwells, small sinusoidal
dithers (peak-to-peak below the backlash unless told otherwise) and long slow sweeps.
"""

from __future__ import annotations

import math

import numpy as np

_MOVE, _DWELL, _DITHER = 0, 1, 2


def _quantise(values: np.ndarray, quantum: float) -> np.ndarray:
    if quantum <= 0:
        return values
    return np.round(values / quantum) * quantum


def _play(lower: np.ndarray, upper: np.ndarray, start: float, chunk: int = 4096) -> np.ndarray:
    """θ_t = clip(θ_{t−1}, lower_t, upper_t), exactly, looping per direction change only.

    While the output is pushed up it is max(θ, cummax(lower)) until that exceeds upper; then it
    is min(θ, cummin(upper)) until that falls below lower, and so on.
    """
    n = lower.size
    out = np.empty(n)
    theta = min(max(start, lower[0]), upper[0])
    pushing_up = True
    i = 0
    length = chunk
    while i < n:
        end = min(n, i + length)
        if pushing_up:
            candidate = np.maximum(np.maximum.accumulate(lower[i:end]), theta)
            broken = np.flatnonzero(candidate > upper[i:end])
        else:
            candidate = np.minimum(np.minimum.accumulate(upper[i:end]), theta)
            broken = np.flatnonzero(candidate < lower[i:end])
        if broken.size:
            stop = i + broken[0]
            out[i:stop] = candidate[: broken[0]]
            theta = upper[stop] if pushing_up else lower[stop]
            out[stop] = theta
            pushing_up = not pushing_up
            i = stop + 1
            length = chunk
        else:
            out[i:end] = candidate
            theta = candidate[-1]
            i = end
            length *= 2
    return out


def _segments(
    rng: np.random.Generator,
    duration_s: float,
    dither_amplitude_deg: float,
    travel_limit_deg: float,
    start_deg: float,
) -> dict[str, np.ndarray]:
    """Random motion programme; one Python iteration per segment (moves last seconds)."""
    rows: list[tuple[int, float, float, float, float, float, float, float]] = []
    t = 0.0
    x = start_deg
    while t < duration_s:
        u = rng.random()
        if u < 0.55 or u >= 0.90:
            if u < 0.55:  # point-to-point move
                distance = math.exp(rng.uniform(math.log(0.3), math.log(40.0)))
                speed = math.exp(rng.uniform(math.log(0.05), math.log(4.0)))
                accel = rng.uniform(2.0, 20.0)
            else:  # long slow sweep
                distance = rng.uniform(20.0, 90.0)
                speed = rng.uniform(0.02, 0.3)
                accel = 2.0
            sign = 1.0 if rng.random() < 0.5 else -1.0
            if abs(x + sign * distance) > travel_limit_deg:
                sign = -sign
            if abs(x + sign * distance) > travel_limit_deg:
                distance = travel_limit_deg - abs(x)
            if speed * speed / accel >= distance:  # triangular profile
                t_accel = math.sqrt(distance / accel)
                peak = accel * t_accel
                t_cruise = 0.0
            else:
                t_accel = speed / accel
                peak = speed
                t_cruise = (distance - speed * t_accel) / speed
            length = 2.0 * t_accel + t_cruise
            rows.append((_MOVE, t, length, x, sign * distance, accel, peak, t_accel))
            x += sign * distance
        elif u < 0.75:  # dwell
            length = rng.uniform(1.0, 60.0)
            rows.append((_DWELL, t, length, x, 0.0, 0.0, 0.0, 0.0))
        else:  # dither: amplitude A, frequency f, whole cycles so it ends where it began
            amplitude = dither_amplitude_deg * rng.uniform(0.25, 1.0)
            frequency = rng.uniform(0.1, 1.0)
            length = int(rng.integers(3, 30)) / frequency
            rows.append((_DITHER, t, length, x, 0.0, amplitude, frequency, 0.0))
        t += length
    table = np.array(rows, dtype=float)
    names = ("kind", "start", "length", "x0", "distance", "p1", "p2", "p3")
    return {name: table[:, k] for k, name in enumerate(names)}


def _trajectory(
    segments: dict[str, np.ndarray], t_rel: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Commanded position and acceleration (deg, deg/s²) at t_rel, vectorised over samples."""
    seg = np.searchsorted(segments["start"], t_rel, side="right") - 1
    kind = segments["kind"][seg]
    tau = t_rel - segments["start"][seg]
    x0 = segments["x0"][seg]
    position = x0.copy()
    accel = np.zeros_like(t_rel)

    move = kind == _MOVE
    if np.any(move):
        ts = tau[move]
        total = segments["length"][seg[move]]
        signed = segments["distance"][seg[move]]
        a = segments["p1"][seg[move]]
        peak = segments["p2"][seg[move]]
        t_a = segments["p3"][seg[move]]
        distance = np.abs(signed)
        sign = np.sign(signed)
        ts = np.minimum(ts, total)
        travelled = np.where(
            ts < t_a,
            0.5 * a * ts**2,
            np.where(
                ts < total - t_a,
                0.5 * a * t_a**2 + peak * (ts - t_a),
                distance - 0.5 * a * (total - ts) ** 2,
            ),
        )
        position[move] += sign * travelled
        accel[move] = sign * np.where(ts < t_a, a, np.where(ts < total - t_a, 0.0, -a))

    dither = kind == _DITHER
    if np.any(dither):
        amplitude = segments["p1"][seg[dither]]
        omega = 2.0 * np.pi * segments["p2"][seg[dither]]
        wave = np.sin(omega * tau[dither])
        position[dither] += amplitude * wave
        accel[dither] = -amplitude * omega**2 * wave
    return position, accel


def _transient_torque(
    rng: np.random.Generator, t_rel: np.ndarray, rate_per_h: float, torque_nm: float
) -> np.ndarray:
    if rate_per_h <= 0 or torque_nm == 0 or t_rel.size == 0:
        return np.zeros_like(t_rel)
    duration = float(t_rel[-1])
    count = int(rng.poisson(rate_per_h * duration / 3600.0))
    starts = rng.uniform(0.0, duration, count)
    lengths = rng.uniform(2.0, 30.0, count)
    levels = torque_nm * rng.uniform(0.5, 1.0, count) * rng.choice([-1.0, 1.0], count)
    steps = np.zeros(t_rel.size + 1)
    np.add.at(steps, np.searchsorted(t_rel, starts), levels)
    np.add.at(steps, np.searchsorted(t_rel, starts + lengths), -levels)
    return np.cumsum(steps)[:-1]


def mesh_torque_nm(
    displacement_deg: np.ndarray, backlash_deg: float, stiffness_nm_per_deg: float
) -> np.ndarray:
    """τ(δ) = k (δ − sign(δ)·b/2) outside the dead band |δ| ≤ b/2, else 0."""
    half = backlash_deg / 2.0
    excess = np.abs(displacement_deg) - half
    return np.sign(displacement_deg) * stiffness_nm_per_deg * np.maximum(excess, 0.0)


def drive_response(
    t_s: np.ndarray,
    commanded_deg: np.ndarray,
    commanded_accel_deg_s2: np.ndarray,
    *,
    seed: int,
    backlash_deg: float,
    ratio: float = 60.0,
    stiffness_nm_per_deg: float = 2.0e5,
    friction_torque_nm: float = 100.0,
    unbalance_torque_nm: float = 0.0,
    load_inertia_kgm2: float = 10.0,
    torque_per_amp_nm: float = 45.0,
    encoder_quantum_deg: float = 0.0001,
    motor_quantum_deg: float = 360.0 / 2**16,
    noise_deg: float = 0.00005,
    motor_noise_deg: float = 0.001,
    current_noise_a: float = 0.05,
    transient_rate_per_h: float = 0.0,
    transient_torque_nm: float = 0.0,
) -> dict[str, np.ndarray]:
    """Encoders and current of the drive (module docstring) following a commanded trajectory.

    Returns t_s, commanded_deg, actual_deg (load encoder), motor_deg (motor encoder, degrees of
    motor rotation), current_a, and the truth: load_true_deg, mesh_torque_nm,
    external_torque_nm, plus 0-d arrays backlash_deg and lost_motion_deg (b + 2 T_f / k, the
    lost motion at a friction-dominated reversal).
    """
    if backlash_deg < 0 or stiffness_nm_per_deg <= 0 or friction_torque_nm < 0:
        raise ValueError("backlash must be >= 0, stiffness > 0 and friction >= 0")
    if ratio == 0:
        raise ValueError("ratio must be non-zero")
    rng = np.random.default_rng(seed)
    t = np.asarray(t_s, dtype=float)
    commanded = np.asarray(commanded_deg, dtype=float)
    n = commanded.size
    external = (
        unbalance_torque_nm * np.sin(np.radians(commanded))
        + load_inertia_kgm2 * np.radians(np.asarray(commanded_accel_deg_s2, dtype=float))
        + _transient_torque(rng, t - t[0], transient_rate_per_h, transient_torque_nm)
    )
    k = stiffness_nm_per_deg
    half = backlash_deg / 2.0
    push = external + friction_torque_nm
    hold = external - friction_torque_nm
    delta_plus = push / k + np.where(push >= 0, half, -half)
    delta_minus = hold / k + np.where(hold > 0, half, -half)
    load = _play(commanded - delta_plus, commanded - delta_minus, commanded[0] - half)
    torque = mesh_torque_nm(commanded - load, backlash_deg, k)

    actual = _quantise(load + rng.normal(0.0, noise_deg, n), encoder_quantum_deg)
    motor = _quantise(ratio * commanded + rng.normal(0.0, motor_noise_deg, n), motor_quantum_deg)
    current = torque / torque_per_amp_nm + rng.normal(0.0, current_noise_a, n)
    return {
        "t_s": t,
        "commanded_deg": commanded,
        "actual_deg": actual,
        "motor_deg": motor,
        "current_a": current,
        "load_true_deg": load,
        "mesh_torque_nm": torque,
        "external_torque_nm": external,
        "backlash_deg": np.asarray(float(backlash_deg)),
        "lost_motion_deg": np.asarray(backlash_deg + 2.0 * friction_torque_nm / k),
    }


def simulate_drive(
    seed: int,
    duration_s: float,
    sample_rate_hz: float,
    backlash_deg: float,
    ratio: float = 60.0,
    *,
    dither_amplitude_deg: float | None = None,
    travel_limit_deg: float = 110.0,
    start_deg: float = 0.0,
    t0_s: float = 1_772_323_200.0,
    **drive: float,
) -> dict[str, np.ndarray]:
    """Simulate `duration_s` of random mixed motion sampled at `sample_rate_hz`.

    `drive` takes the keyword parameters of `drive_response` (stiffness_nm_per_deg,
    friction_torque_nm, unbalance_torque_nm, load_inertia_kgm2, torque_per_amp_nm,
    encoder_quantum_deg, motor_quantum_deg, noise_deg, motor_noise_deg, current_noise_a,
    transient_rate_per_h, transient_torque_nm). `dither_amplitude_deg` is the largest dither
    amplitude (default 0.45·max(b, 0.002°), a peak-to-peak below the backlash).
    Returns the arrays of `drive_response`; t_s starts at `t0_s` (epoch seconds).
    """
    if sample_rate_hz <= 0 or duration_s <= 0:
        raise ValueError("duration and sample rate must be positive")
    rng = np.random.default_rng(seed)
    if dither_amplitude_deg is None:
        dither_amplitude_deg = 0.45 * max(backlash_deg, 0.002)
    n = int(round(duration_s * sample_rate_hz))
    t_rel = np.arange(n) / sample_rate_hz
    segments = _segments(rng, duration_s, dither_amplitude_deg, travel_limit_deg, start_deg)
    commanded, accel = _trajectory(segments, t_rel)
    return drive_response(
        t0_s + t_rel,
        commanded,
        accel,
        seed=seed + 1,
        backlash_deg=backlash_deg,
        ratio=ratio,
        **drive,
    )
