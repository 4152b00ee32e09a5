"""The plant's parameters from recordings: the multiple-shooting fit and what it can tell.

`identify` fits the free `PlantParameters` and every window's initial state by
Levenberg–Marquardt (`least_squares`) on the whitened residuals of `shooting`, then reads the
uncertainty off the Gauss–Newton matrix at the solution: the window states eliminated (their
Schur complement, so each parameter's error includes what the states could absorb), scaled by
each coordinate's allowed span, scaled by the residual variance `σ̂² = |r|² / (m − n − 12 W)`
and by the residuals' correlation time (`correlation_time`).
Where every recording has its reference (the pose the controller was told to follow), the
least-squares fit is refined by instrumental variables (`least_squares.instrumental_variables`),
the instruments the residuals' Jacobian with the reference's torques in place of the recorded
ones (`shooting.reference_torques` under the fitted plant): a closed loop's recorded torques
answer its encoders' errors, which biases least squares (the servo's lag most), and the
reference's do not; the uncertainty is then the instrumental estimate's
(`least_squares.information`).
Directions whose singular value the data leave near zero, or whose σ passes
`unidentified_spread` of the span, are the fit's unidentifiable directions, named by the
parameters that make them up; a parameter along one is reported without a confident value,
and so is a non-negative one (a friction) whose σ passes that fraction of its value
(`determined`).
"""

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hexjax.identification import least_squares, parameters, shooting
from hexjax.mechanism.dynamics import Model

__all__ = [
    "Direction",
    "Identification",
    "Settings",
    "correlation_time",
    "determined",
    "identify",
    "prediction_error",
    "uncertainty",
]


class Settings(NamedTuple):
    """How the fit runs.

    Attributes:
      window_steps: control steps of each shooting window.
      windows: windows per recording (spread evenly over it).
      iterations: most Levenberg–Marquardt linearisations.
      noise: the residuals' divisors.
      tolerance: stop when a step lowers the cost by less than this fraction.
      instrumental_steps: most instrumental-variable steps after least squares, where every
        recording has its reference (0: least squares alone).
      unidentified_spread: a direction (or parameter) whose σ passes this fraction of its
        bounds' span (in its coordinate, a logarithm's for a log one) is unidentifiable.
    """

    window_steps: int
    windows: int
    iterations: int
    noise: shooting.Noise
    tolerance: float = 1e-9
    instrumental_steps: int = 10
    unidentified_spread: float = 0.1


class Direction(NamedTuple):
    """A direction of the scaled parameter space, with how well the data fix it.

    Attributes:
      singular_value: () of the scaled, state-eliminated Jacobian.
      sigma: () the standard error along it, in spans of the bounds.
      components: (name, weight) of its largest components, |weight| ≥ 0.2, largest first.
    """

    singular_value: float
    sigma: float
    components: tuple[tuple[str, float], ...]


class Identification(NamedTuple):
    """A finished fit.

    Attributes:
      params: the fitted `PlantParameters` (the fields not free as given).
      names: (n,) a name per free coordinate (`parameters.coordinate_names`).
      values: (n,) each coordinate's fitted value, SI (a log coordinate's value, not its log).
      errors: (n,) its standard error, SI; inf where the data do not fix it.
      identified: (n,) bool, whether the data determine it (`determined`).
      directions: the scaled space's directions, weakest first.
      unidentified: the directions the data could not determine.
      angle_rms: (6,) RMS of each joint's angle residual, rad.
      residual_scale: () σ̂, the whitened residuals' RMS (≈ 1 if `noise` is the noise).
      correlation_time: () the residuals' integrated autocorrelation time, samples, by which
        the errors' variances are scaled (`correlation_time`).
      instrumental: whether the estimate is the instrumental-variable one.
      least_squares: the Levenberg–Marquardt `least_squares.Solution` it started from
        (`solution` itself where not refined).
      states: (W, 12) each window's fitted initial state.
      windows: each recording's `shooting.Windows`, in the order of `states`.
      predicted: (W, L + 1, 6) each window's predicted encoder reading, rad.
      solution: the estimate's `least_squares.Solution`.
    """

    params: parameters.PlantParameters
    names: list[str]
    values: np.ndarray
    errors: np.ndarray
    identified: np.ndarray
    directions: tuple[Direction, ...]
    unidentified: tuple[Direction, ...]
    angle_rms: np.ndarray
    residual_scale: float
    correlation_time: float
    instrumental: bool
    least_squares: least_squares.Solution
    states: np.ndarray
    windows: tuple[shooting.Windows, ...]
    predicted: np.ndarray
    solution: least_squares.Solution


def _measured(recordings, windows) -> np.ndarray:
    """(W, L + 1, 6) the measured angles of every window."""
    return np.concatenate(
        [
            np.asarray(r.q)[w.starts[:, None] + np.arange(w.steps + 1)[None]]
            for r, w in zip(recordings, windows, strict=True)
        ]
    )


def _problem(nominal, recordings, space, start, settings, dt):
    """The windows, the residual function and the first guess of the window states."""
    recordings = tuple(jax.tree.map(jnp.asarray, r) for r in recordings)
    windows = tuple(
        shooting.window_starts(r.q.shape[0], settings.window_steps, settings.windows)
        for r in recordings
    )
    residuals = shooting.residual_function(space, start, nominal, windows, settings.noise, dt)
    states = jnp.concatenate(
        [
            shooting.initial_states(nominal.geometry, r, w, start.encoder_offset, dt)
            for r, w in zip(recordings, windows, strict=True)
        ]
    )
    return residuals, states, windows, recordings


def identify(
    nominal: Model,
    recordings: tuple[shooting.Recording, ...],
    space: parameters.Space,
    start: parameters.PlantParameters,
    settings: Settings,
    dt: float,
    on_iteration: Callable[[int, float], None] | None = None,
) -> Identification:
    """Fit the free parameters of `space` to recordings of the plant.

    Args:
      nominal: the nominal model the parameters modify.
      recordings: the recordings (every one with a pose, or none: a pose is used only if all
        have one); at least `settings.window_steps + 1` samples each.
      space: the free fields and their bounds.
      start: the first guess, and the values of the fields that are not free.
      settings: windows, iterations, noise levels.
      dt: the recordings' control step, s.
      on_iteration: called with (iteration, cost) after each linearisation.
    """
    if not all(r.pose is not None for r in recordings):
        recordings = tuple(r._replace(pose=None) for r in recordings)
    residuals, states, windows, data = _problem(nominal, recordings, space, start, settings, dt)
    lower, upper = parameters.bounds(space, start)
    z0 = parameters.to_coordinates(space, start)
    fitted = least_squares.levenberg_marquardt(
        residuals, z0, states, lower, upper, data,
        iterations=settings.iterations, tolerance=settings.tolerance, on_iteration=on_iteration,
    )  # fmt: skip
    instrumental = settings.instrumental_steps > 0 and all(
        r.reference is not None for r in recordings
    )
    solution, instrument = fitted, None
    if instrumental:
        solution, instrument = _instrumental(
            nominal, residuals, fitted, space, start, data, settings, dt
        )
    lin = solution.linearisation
    reduced = least_squares.information(lin, instrument)
    r = np.asarray(lin.residuals)
    dof = max(r.size - solution.z.size - solution.s.size, 1)
    scale = float(np.sqrt(np.sum(r**2) / dof))
    correlation = correlation_time(r.reshape(r.shape[0], settings.window_steps + 1, -1))
    span = upper - lower
    names = parameters.coordinate_names(space, start)
    errors_z, directions = uncertainty(
        np.asarray(reduced), span, scale * np.sqrt(correlation), names
    )
    params = parameters.from_coordinates(space, jnp.asarray(solution.z), start)
    values, errors = parameters.in_units(names, solution.z, errors_z)
    angles = r.reshape(r.shape[0], settings.window_steps + 1, -1)[..., :6] * float(
        settings.noise.angle
    )
    return Identification(
        params=params,
        names=names,
        values=values,
        errors=errors,
        identified=determined(
            values, errors, errors_z, lower, span, names, settings.unidentified_spread
        ),
        directions=directions,
        unidentified=tuple(d for d in directions if d.sigma > settings.unidentified_spread),
        angle_rms=np.sqrt(np.mean(angles**2, axis=(0, 1))),
        residual_scale=scale,
        correlation_time=correlation,
        instrumental=instrumental,
        least_squares=fitted,
        states=solution.s,
        windows=windows,
        predicted=_measured(recordings, windows) + angles,
        solution=solution,
    )


def _instrumental(nominal, residuals, solution, space, start, data, settings, dt):
    """The least-squares `solution` refined by instrumental variables, and the instrument's
    linearisation there: the instruments are the residuals' Jacobian on the recordings with
    their reference's torques under the fitted plant (`shooting.reference_torques`)."""
    params = parameters.from_coordinates(space, jnp.asarray(solution.z), start)
    model = parameters.plant_model(params, nominal)
    torques = jax.jit(shooting.reference_torques, static_argnums=2)
    instruments = tuple(r._replace(tau=torques(model, r.reference, dt)) for r in data)
    lower, upper = parameters.bounds(space, start)
    return least_squares.instrumental_variables(
        residuals, jnp.asarray(solution.z), jnp.asarray(solution.s), lower, upper, data,
        instruments, iterations=settings.instrumental_steps,
    )  # fmt: skip


def correlation_time(residuals: np.ndarray) -> float:
    """() `1 + 2 Σ_k ρ_k`, the integrated autocorrelation time of residuals (W, T, c) along T,
    pooled over windows and channels, the sum cut at its first non-positive ρ_k (and at T / 4).

    Gauss–Newton's errors assume independent residuals; a quantised encoder on a slow motion
    errs alike for many samples, so its residuals are correlated in time and the plain errors
    are too small. Their variances are scaled by this factor (the effective sample size's
    correction, as Newey–West's estimator truncated at the first non-positive lag).
    """
    power = np.sum(residuals**2)
    factor = 1.0
    for lag in range(1, max(residuals.shape[1] // 4, 1)):
        rho = np.sum(residuals[:, lag:] * residuals[:, :-lag]) / power
        if not rho > 0:
            break
        factor += 2 * rho
    return float(factor)


NULL = 1e-10  # an eigenvalue below this fraction of the largest counts as zero


def determined(
    values: np.ndarray,
    errors: np.ndarray,
    errors_z: np.ndarray,
    lower: np.ndarray,
    span: np.ndarray,
    names: list[str],
    spread: float,
) -> np.ndarray:
    """(n,) bool: whether the data determine each coordinate.

    Its σ must be within `spread` of its bounds' span (in its coordinate); and a quantity that
    cannot be negative, fitted as it is (a linear coordinate bounded below at 0 or above: a
    friction, a payload's mass), within `spread` of its value too: else a friction of 0.006 ±
    0.062 N·m·s/rad, σ 3 % of a 2 N·m·s/rad span but ten times the value, would count as known.

    Args:
      values, errors: (n,) each coordinate's value and σ in its field's units
        (`parameters.in_units`).
      errors_z: (n,) its σ in its coordinate.
      lower, span: (n,) its coordinate's lower bound and bounds' span.
      names: (n,) the coordinates' names (`parameters.coordinate_names`).
      spread: the largest σ, as a fraction of the span (and of a non-negative one's value).
    """
    non_negative = (lower >= 0) & ~parameters.logarithmic(names)
    within_span = errors_z <= spread * span
    return within_span & (~non_negative | (errors <= spread * np.abs(values)))


def uncertainty(
    reduced: np.ndarray, span: np.ndarray, scale: float, names: list[str]
) -> tuple[np.ndarray, tuple[Direction, ...]]:
    """What a Gauss–Newton matrix says of the coordinates it is of.

    Args:
      reduced: (n, n) the Gauss–Newton matrix of the whitened residuals in the coordinates,
        the windows' states eliminated (`least_squares.reduced_normal`).
      span: (n,) each coordinate's bounds' span, by which the directions are scaled.
      scale: () σ̂, the whitened residuals' scale (1 where they are the noise's).
      names: (n,) the coordinates' names.

    Returns:
      each coordinate's σ (n,), in its coordinate (inf along a null direction), and the
      scaled directions, weakest first.
    """
    errors, directions = _uncertainty(reduced, span, scale)
    return errors, tuple(_named(d, names) for d in directions)


def _uncertainty(reduced: np.ndarray, span: np.ndarray, scale: float):
    """Each coordinate's σ (inf along a null direction) and the scaled directions, weakest
    first, as (singular value, σ in spans, eigenvector)."""
    scaled = reduced * np.outer(span, span)
    eigenvalues, vectors = np.linalg.eigh(scaled)
    null = eigenvalues <= NULL * max(eigenvalues.max(initial=0.0), np.finfo(float).tiny)
    inverse = np.where(null, 0.0, 1.0 / np.where(null, 1.0, eigenvalues))
    covariance = scale**2 * (vectors * inverse) @ vectors.T
    errors = np.sqrt(np.clip(np.diagonal(covariance), 0.0, None)) * span
    along_null = np.any(np.abs(vectors[:, null]) > 1e-3, axis=1)
    errors = np.where(along_null, np.inf, errors)
    singular = np.sqrt(np.clip(eigenvalues, 0.0, None))
    sigma = np.where(null, np.inf, scale / np.where(null, 1.0, singular))
    return errors, list(zip(singular, sigma, vectors.T, strict=True))


def _named(direction, names: list[str]) -> Direction:
    singular, sigma, vector = direction
    order = np.argsort(-np.abs(vector))
    components = tuple((names[i], float(vector[i])) for i in order if abs(vector[i]) >= 0.2)
    return Direction(float(singular), float(sigma), components)


def prediction_error(
    nominal: Model,
    recording: shooting.Recording,
    params: parameters.PlantParameters,
    settings: Settings,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """How well `params` predict a recording: each window's initial state fitted, the
    parameters held, the angle residuals' RMS.

    Returns:
      (6,) RMS of each joint's predicted minus measured angle, rad; and the predicted encoder
      readings (W, L + 1, 6), rad, of windows whose first samples are `window_starts`'.
    """
    space = (parameters.Free("torque_bias", -np.inf, np.inf),)  # held: bounds at its value
    z = parameters.to_coordinates(space, params)
    recordings = (recording._replace(pose=None),)
    residuals, states, windows, data = _problem(nominal, recordings, space, params, settings, dt)
    fixed = np.asarray(z)
    solution = least_squares.levenberg_marquardt(
        residuals, z, states, fixed, fixed, data,
        iterations=settings.iterations, tolerance=settings.tolerance,
    )  # fmt: skip
    r = np.asarray(jax.jit(residuals)(solution.z, solution.s, data))
    angles = r.reshape(r.shape[0], settings.window_steps + 1, 6) * float(settings.noise.angle)
    return np.sqrt(np.mean(angles**2, axis=(0, 1))), _measured(recordings, windows) + angles
