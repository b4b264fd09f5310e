"""Tyre envelopment: the effective road that a point-contact tyre model should see (seed §2.6).

A point-contact tyre follows every sample of the road, so a step or a sharp-edged pothole
reaches the wheel as a jump that no real tyre transmits: the contact patch bridges short
features and spreads sharp ones over about its own length. The functions here pre-filter a
:class:`~suspopt.road.RoadProfile` into the *effective road* (Zegelaar 1998, Schmeitz 2004):
the height that, fed to a point-contact tyre (``kt (zr - zu)``), gives the vertical force the
real tyre would feel on the real road. Pass the result to :meth:`RoadProfile.at_speed` as any
other profile.

- :func:`radial_spring`: the seed's radial-spring tyre (Smith 1977; Bernard et al. 1981;
  Crolla et al. 1984): N radial springs round the tread, the effective road from the
  quasi-static vertical force balance at each position.
- :func:`moving_average`: the cheap alternative, a centred average over the contact length.
- :func:`contact_length`: the flat-road contact length 2 sqrt(2 R d0 - d0²).
- :func:`spring_deflections`: which springs touch, and by how much, for a given wheel centre.

The filters are quasi-static and geometric (no tyre mass, no speed dependence), and the tread
has no bending stiffness: each spring is independent, as in the seed's model, which "does not
admit enveloping" in the sense of Davis (1974), who coupled neighbouring springs.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import positive, real_scalar
from ..errors import SolverError
from .profile import RoadProfile

__all__ = ["contact_length", "moving_average", "radial_spring", "spring_deflections"]

#: Number of (position, spring) pairs evaluated at once: bounds memory (a few tens of arrays
#: of this many float64 values) and keeps them in cache (larger chunks run slower).
_CHUNK_ELEMENTS = 100_000
#: Absolute tolerance on the wheel-centre height [m] of the force balance.
_TOL_Z = 1e-13
_MAX_ITER = 200


# --------------------------------------------------------------------------------------------
# validation


def _check_profile(where: str, profile: object) -> RoadProfile:
    if not isinstance(profile, RoadProfile):
        raise TypeError(
            f"{where}: profile must be a suspopt.road.RoadProfile; got {type(profile).__name__}."
        )
    return profile


def _check_tyre(where: str, radius_m: object, static_deflection_m: object) -> tuple[float, float]:
    R = positive(where, "radius_m", radius_m, unit="m")
    d0 = real_scalar(where, "static_deflection_m", static_deflection_m, unit="m")
    if not 0.0 < d0 < 0.5 * R:
        raise ValueError(
            f"{where}: static_deflection_m must satisfy 0 < static_deflection_m < radius_m/2 "
            f"= {0.5 * R:g} [m]; got {d0!r}."
        )
    return R, d0


def _check_n_springs(where: str, n_springs: object) -> int:
    if isinstance(n_springs, bool) or not isinstance(n_springs, (int, np.integer)) or n_springs < 8:
        raise ValueError(f"{where}: n_springs must be an integer >= 8; got {n_springs!r}.")
    return int(n_springs)


def _tracks(profile: RoadProfile, track: int | None) -> list[int]:
    if track is None:
        return list(range(profile.n_tracks))
    profile.track(track)  # validates
    return [int(track)]


def _result(
    profile: RoadProfile, track: int | None, tracks: list[np.ndarray], what: str
) -> RoadProfile:
    z = tracks[0] if (track is not None or profile.z.ndim == 1) else np.vstack(tracks)
    label = f"{profile.label}, {what}" if profile.label else what
    if track is not None and profile.n_tracks > 1:
        label += f" (track {track})"
    return RoadProfile(profile.x, z, label)


# --------------------------------------------------------------------------------------------
# contact length and moving average


def contact_length(radius_m: float, static_deflection_m: float) -> float:
    """Contact length of a rigid-ring tyre pressed onto a flat road: 2 sqrt(2 R d0 - d0²).

    The chord cut from a circle of radius R by a line R - d0 below its centre.

    Parameters
    ----------
    radius_m : float
        Unloaded tyre radius R [m], > 0.
    static_deflection_m : float
        Static (radial) tyre deflection d0 [m], 0 < d0 < R/2.

    Returns
    -------
    float
        Contact-patch length [m].

    Raises
    ------
    ValueError
        R <= 0, or d0 outside (0, R/2).

    Examples
    --------
    >>> contact_length(0.5, 0.1)  # a 3-4-5 triangle: 2 * sqrt(0.5² - 0.4²)
    0.6
    >>> round(contact_length(0.3, 0.015), 4)
    0.1873
    """
    R, d0 = _check_tyre("contact_length", radius_m, static_deflection_m)
    return 2.0 * math.sqrt(2.0 * R * d0 - d0 * d0)


def _box(z: np.ndarray, dx: float, length_m: float) -> np.ndarray:
    """Centred average of the piecewise-linear road over exactly ``length_m`` [m].

    Beyond the ends the road is held at its end values ("nearest" padding).
    """
    n = z.size
    mean = float(np.mean(z))
    zz = z - mean  # smaller cumulative sums, smaller round-off
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (zz[1:] + zz[:-1]))))  # ∫ in sample units

    def integral(u: np.ndarray) -> np.ndarray:
        i = np.clip(np.floor(u), 0, n - 2).astype(np.intp)
        t = u - i
        inside = cum[i] + zz[i] * t + 0.5 * (zz[i + 1] - zz[i]) * t * t
        before = zz[0] * u
        after = cum[-1] + zz[-1] * (u - (n - 1))
        return np.where(u < 0, before, np.where(u > n - 1, after, inside))

    half = 0.5 * length_m / dx
    u = np.arange(n, dtype=float)
    return mean + (integral(u + half) - integral(u - half)) / (2.0 * half)


def moving_average(
    profile: RoadProfile, length_m: float, *, track: int | None = None
) -> RoadProfile:
    """Tyre-patch filter: the centred moving average of the road over a contact length.

    z_eff(x) = (1/L) ∫ z(s) ds over [x - L/2, x + L/2], with z the piecewise-linear road
    through the samples (so L need not be a whole number of samples) and the road held at
    its end values beyond the profile ("nearest" padding: the output has the input's grid).
    On a sine of wavelength λ the gain is sin(πL/λ)/(πL/λ) and there is no phase shift; a
    step becomes a linear ramp of length L centred on it. Cheaper than
    :func:`radial_spring` and the usual first approximation (use
    ``L = contact_length(R, d0)``), but it neither starts a step's rise as early nor
    bridges a narrow pit as well as the radial-spring tyre.

    Parameters
    ----------
    profile : RoadProfile
        The road [m].
    length_m : float
        Averaging length L [m], > 0 and at least 2 samples (>= 2 ``profile.dx_m``).
    track : int, optional
        Filter only this track and return it as a single-track profile (default: every
        track, same shape as ``profile.z``).

    Returns
    -------
    RoadProfile
        The effective road [m] on ``profile.x``, labelled ``"<label>, moving average L m"``.

    Raises
    ------
    ValueError
        L <= 0, L shorter than 2 samples, or an unknown track.

    Examples
    --------
    >>> import math
    >>> from suspopt.road import sine
    >>> road = sine(wavelength_m=2.0, amplitude_m=0.01, length_m=20.0, dx_m=0.01)
    >>> eff = moving_average(road, 0.5)
    >>> gain = math.sin(math.pi * 0.5 / 2.0) / (math.pi * 0.5 / 2.0)
    >>> round(float(eff.z[1050]) / 0.01, 3), round(gain, 3)  # at a crest, x = 10.5 m
    (0.9, 0.9)
    """
    where = "moving_average"
    _check_profile(where, profile)
    L = positive(where, "length_m", length_m, unit="m")
    dx = profile.dx_m
    if L < 2.0 * dx * (1.0 - 1e-9):
        raise ValueError(
            f"{where}: length_m must span at least 2 samples (2 dx_m = {2.0 * dx:g} m) [m]; "
            f"got {L!r}."
        )
    tracks = _tracks(profile, track)
    out = [_box(profile.track(i), dx, L) for i in tracks]
    return _result(profile, track, out, f"moving average {L:g} m")


# --------------------------------------------------------------------------------------------
# radial-spring tyre


def _springs(n_springs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles θ_i = 2π i / N wrapped to (-π, π] [rad] (0 straight down, > 0 forward)."""
    phi = 2.0 * np.pi * np.arange(n_springs) / n_springs
    theta = np.where(phi > np.pi, phi - 2.0 * np.pi, phi)
    return theta, np.sin(phi), np.cos(phi)


def _interp(z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``z`` at fractional sample index ``u``, held beyond the ends."""
    n = z.size
    i = np.clip(np.floor(u), 0, n - 2).astype(np.intp)
    t = np.clip(u - i, 0.0, 1.0)
    return z[i] + t * (z[i + 1] - z[i])


def _deflections(z, dx, u_c, zc, zmax, R, sin, cos):
    """Compression of each spring [m] and its rate with the centre height [-].

    The ray of spring (sin, cos) from the centre (u_c [samples], zc [m]) reaches the
    point (u_c + r sin/dx, zc - r cos) at length r; it enters the ground at the first r
    where g(r) = z_road - (zc - r cos) >= 0. Below r_lo = (zc - zmax)/cos the ray is above
    every road point it can reach (``zmax`` bounds the road within R of the centre), and
    between r_lo and R g is linear in r between the grid abscissae the ray crosses, so its
    values there and at r_lo and R locate the first crossing exactly (linear
    interpolation), all positions and springs at once.

    Shapes: z (n,); u_c, zc, zmax (P,); sin, cos (S,) with cos > 0. Returns two (P, S).
    """
    n = z.size
    zc2 = zc[:, None]
    uc2 = u_c[:, None]
    r_lo = np.clip((zc2 - zmax[:, None]) / cos, 0.0, R)
    rate = sin / dx  # samples per metre of ray
    ua = uc2 + r_lo * rate
    ub = uc2 + R * rate
    forward = sin >= 0.0
    sig = np.where(forward, 1.0, -1.0)
    j = np.where(forward, np.floor(ua) + 1.0, np.ceil(ua) - 1.0)  # first abscissa crossed
    span = np.abs(ub - ua)
    n_cross = int(np.ceil(span.max())) if span.size else 0
    g_prev = _interp(z, ua) - zc2 + r_lo * cos
    g_R = _interp(z, ub) - zc2 + R * cos
    r_prev = r_lo
    found = g_prev >= 0.0  # only if the centre is below zmax, or on a flat stretch
    at_start = found
    r_star = np.where(found, r_lo, R)
    slope = np.broadcast_to(1.0 / cos, r_lo.shape)  # dr/dzc at the crossing
    with np.errstate(divide="ignore", invalid="ignore"):
        for m in range(n_cross + 1):
            if m < n_cross:
                valid = sig * (ub - j) > 0.0
                r_m = np.where(valid, (j - uc2) / rate, R)
                z_m = z[np.clip(j, 0, n - 1).astype(np.intp)]
                g_m = np.where(valid, z_m - zc2 + r_m * cos, g_R)
                j = j + sig
            else:
                r_m, g_m = R, g_R
            dg = g_m - g_prev
            piece = (r_m - r_prev) / dg
            new = ~found & (g_m >= 0.0)  # the first crossing lies in (r_prev, r_m]
            r_star = np.where(new, r_prev - g_prev * piece, r_star)
            slope = np.where(new | (at_start & (dg > 0.0)), piece, slope)
            found = found | new
            at_start = at_start & ~(dg > 0.0)
            r_prev, g_prev = r_m, g_m
            if found.all():
                break
    delta = np.where(found, np.maximum(R - r_star, 0.0), 0.0)
    ddelta = np.where(delta > 0.0, -slope, 0.0)
    return delta, ddelta


def _window(z: np.ndarray, dx: float, R: float) -> tuple[np.ndarray, np.ndarray]:
    """Road maximum and minimum [m] over the grid points within R + dx of each sample."""
    w = int(math.ceil(R / dx)) + 1
    size = 2 * w + 1
    from scipy.ndimage import (  # lazy: scipy.signal/ndimage take ~0.5 s to import
        maximum_filter1d,
        minimum_filter1d,
    )

    return (maximum_filter1d(z, size, mode="nearest"), minimum_filter1d(z, size, mode="nearest"))


def _radial_track(z, dx, R, d0, sin_all, cos_all) -> np.ndarray:
    """Effective road [m] of one track under the radial-spring tyre."""
    n = z.size
    lower = cos_all > 1e-9
    sin_l, cos_l = sin_all[lower], cos_all[lower]
    F0 = float(np.sum(np.maximum(R - (R - d0) / cos_l, 0.0) * cos_l))  # flat road, k = 1
    zmax, zmin = _window(z, dx, R)
    margin = 1e-3 * d0
    # The road lies between zmin and zmax wherever a spring can reach, so the centre height
    # lies between the flat-road heights on those two levels (first crossings are monotone
    # in the road).
    lo_all = zmin + (R - d0) - margin
    hi_all = zmax + (R - d0) + margin
    guess_all = np.clip(_box(z, dx, contact_length(R, d0)) + (R - d0), lo_all, hi_all)
    u_all = np.arange(n, dtype=float)
    zc_all = np.empty(n)

    # A spring can touch at a centre height >= lo only if its tip lo - R cos is below zmax.
    cos_need = (lo_all - zmax) / R
    rays = np.where(cos_l > cos_need.min() - 1e-12)[0]
    chunk = max(64, _CHUNK_ELEMENTS // rays.size)

    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        use = cos_l > cos_need[sl].min() - 1e-12
        zc_all[sl] = _balance(
            z,
            dx,
            u_all[sl],
            zmax[sl],
            lo_all[sl],
            hi_all[sl],
            guess_all[sl],
            R,
            sin_l[use],
            cos_l[use],
            F0,
        )
    return zc_all - (R - d0)


def _balance(z, dx, u_c, zmax, lo, hi, guess, R, sin, cos, F0) -> np.ndarray:
    """Centre heights [m] where the springs' vertical force equals F0.

    Safeguarded Newton (Numerical Recipes' rtsafe) on every position at once: F is
    piecewise linear and decreasing in the centre height, so Newton lands on the root of a
    linear piece in a step or two; it falls back to bisection when a step would leave the
    bracket or not halve, so it converges even where F jumps.
    """
    out = np.clip(guess, lo, hi)
    idx = np.arange(out.size)
    zc, lo, hi = out.copy(), lo.copy(), hi.copy()
    step_old = hi - lo
    for _ in range(_MAX_ITER):
        delta, ddelta = _deflections(z, dx, u_c[idx], zc, zmax[idx], R, sin, cos)
        f = delta @ cos - F0
        df = ddelta @ cos
        lo = np.where(f > 0.0, zc, lo)
        hi = np.where(f < 0.0, zc, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = zc - f / df
        tiny = (df < 0.0) & (np.abs(newton - zc) <= _TOL_Z)  # converged
        ok = (df < 0.0) & (newton > lo) & (newton < hi) & (np.abs(2.0 * f) <= np.abs(step_old * df))
        new = np.where(tiny, np.clip(newton, lo, hi), np.where(ok, newton, 0.5 * (lo + hi)))
        step = np.abs(new - zc)
        done = (f == 0.0) | tiny | (step <= _TOL_Z) | (hi - lo <= _TOL_Z)
        out[idx] = np.where(f == 0.0, zc, new)
        keep = ~done
        if not keep.any():
            return out
        idx, zc, lo, hi, step_old = idx[keep], new[keep], lo[keep], hi[keep], step[keep]
    raise SolverError(
        f"radial_spring: the vertical force balance did not converge at {idx.size} "
        f"positions in {_MAX_ITER} iterations (first at sample {int(idx[0])})."
    )


def radial_spring(
    profile: RoadProfile,
    *,
    radius_m: float = 0.3,
    static_deflection_m: float = 0.015,
    n_springs: int = 360,
    track: int | None = None,
) -> RoadProfile:
    """Effective road under the seed's radial-spring tyre (§2.6).

    The tyre is a rigid hub with ``n_springs`` radial springs of free length R at equal
    angles θ_i = 2π i / N (θ from straight down, positive forward; only the lower half,
    |θ| < 90°, can touch). With the wheel centre at (x_c, z_c) each spring is compressed
    by δ = R - r, r the distance along its ray to the first point where the ray enters the
    road (the piecewise-linear road through the samples; δ = 0 if it does not reach it), and
    pushes the hub with k δ along the ray, k δ cos θ upwards. k is the same for every spring
    and is set so that on a flat road the tyre carries its load at the static deflection
    d0; since only force ratios matter, F0 = Σ max(R - (R - d0)/cos θ_i, 0) cos θ_i (k = 1).
    At every road position the centre height z_c at which Σ δ_i cos θ_i = F0 is found (the
    quasi-static balance under the static wheel load), and the effective road is

        z_eff(x_c) = z_c(x_c) - (R - d0),

    the height a point-contact tyre must follow to feel the same vertical force
    (the "effective road" of Zegelaar 1998 and Schmeitz 2004). A flat road, whatever its
    level, comes back unchanged.

    What to expect: long waves pass unchanged; features shorter than the contact length
    ``contact_length(R, d0)`` are bridged (a narrow pothole dips the effective road by much
    less than its depth); a step is spread over about the contact length, and the effective
    road **starts rising before the step**, as soon as the front springs touch its edge
    (about sqrt(R² - (R - d0 - h)²) ahead for a step of height h), reaching h about a
    contact half-length after it.

    Algorithm: for each spring the first ray-road crossing is located exactly between the
    grid abscissae the ray crosses, for all positions and springs at once with numpy; the
    balance is solved for all positions at once by a safeguarded Newton iteration
    (bisection fallback) to 1e-13 m, usually in 2-5 force evaluations; only springs that
    can reach the road are evaluated, and positions are processed in chunks to bound
    memory. Beyond the ends of the profile the road is held at its end values.

    Parameters
    ----------
    profile : RoadProfile
        The road [m]. Its spacing ``dx_m`` must be at most a third of the contact
        length (3 samples per patch).
    radius_m : float
        Unloaded tyre radius R [m], > 0 (default 0.3 m).
    static_deflection_m : float
        Static tyre deflection d0 under the wheel load [m], 0 < d0 < R/2 (default 15 mm;
        for a given tyre, d0 = static wheel load / kt).
    n_springs : int
        Number of radial springs N round the whole tread, integer >= 8 (default 360, which
        the seed's authors found adequate).
    track : int, optional
        Filter only this track and return it as a single-track profile (default: every
        track, same shape as ``profile.z``).

    Returns
    -------
    RoadProfile
        The effective road z_eff [m] on ``profile.x``, labelled
        ``"<label>, radial-spring tyre R=<R> m"``.

    Raises
    ------
    ValueError
        R <= 0; d0 outside (0, R/2); ``n_springs`` not an integer >= 8; ``profile.dx_m``
        above ``contact_length(R, d0) / 3``; an unknown track.
    TypeError
        ``profile`` is not a RoadProfile.
    suspopt.SolverError
        The force balance did not converge (not expected: the iteration is bracketed).

    See Also
    --------
    moving_average : cheaper tyre-patch filter.
    spring_deflections : the springs' compressions for a given wheel centre.

    References
    ----------
    Seed chapter, §2.6 (the radial-spring tyre, 360 springs, stiffness from the static
    deflection), after Smith (1977), Bernard et al. (1981) and Crolla et al. (1984).
    D. C. Davis, "A radial-spring terrain-enveloping tire model", Vehicle System Dynamics
    3 (1974) (inter-radial springs, not modelled here).
    P. W. A. Zegelaar, "The dynamic response of tyres to brake torque variations and road
    unevennesses", PhD thesis, TU Delft, 1998; A. J. C. Schmeitz, "A semi-empirical
    three-dimensional model of the pneumatic tyre rolling over arbitrarily uneven road
    surfaces", PhD thesis, TU Delft, 2004 (the effective road plane).

    Examples
    --------
    >>> from suspopt.road import flat, step
    >>> road = flat(2.0, dx_m=0.01).with_event(1.0, step(0.02))
    >>> eff = radial_spring(road)
    >>> eff.label
    'flat + step 0.02 m at 1 m, radial-spring tyre R=0.3 m'
    >>> bool(abs(eff.z[0]) < 1e-12), bool(abs(eff.z[-1] - 0.02) < 1e-12)
    (True, True)
    >>> bool(eff.z[95] > 0.0)  # 5 cm before the step the front springs already touch it
    True
    """
    where = "radial_spring"
    _check_profile(where, profile)
    R, d0 = _check_tyre(where, radius_m, static_deflection_m)
    N = _check_n_springs(where, n_springs)
    dx = profile.dx_m
    limit = contact_length(R, d0) / 3.0
    if dx > limit * (1.0 + 1e-9):
        raise ValueError(
            f"{where}: dx_m must be <= contact_length/3 = {limit:.4g} m for R={R:g} m, "
            f"d0={d0:g} m (three samples per contact patch) [m]; got dx_m={dx:g} m. "
            "Resample the profile more finely."
        )
    tracks = _tracks(profile, track)
    _, sin, cos = _springs(N)
    out = [_radial_track(profile.track(i), dx, R, d0, sin, cos) for i in tracks]
    return _result(profile, track, out, f"radial-spring tyre R={R:g} m")


def spring_deflections(
    profile: RoadProfile,
    x_m,
    centre_z_m,
    *,
    radius_m: float = 0.3,
    n_springs: int = 360,
    track: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Compression of each radial spring with the wheel centre at given points.

    The geometry of :func:`radial_spring` without the force balance: spring i points at
    θ_i = 2π i / N from straight down (positive forward) and is compressed by R - r, r the
    distance along its ray to where it first enters the road (0 if it does not reach it).

    Parameters
    ----------
    profile : RoadProfile
        The road [m] (held at its end values beyond the profile).
    x_m : array_like
        Wheel-centre positions along the road [m], shape (P,) or scalar.
    centre_z_m : array_like
        Wheel-centre heights [m], broadcast against ``x_m``.
    radius_m : float
        Unloaded tyre radius R [m], > 0 (default 0.3 m).
    n_springs : int
        Number of springs N, integer >= 8 (default 360).
    track : int
        Which track (default 0).

    Returns
    -------
    theta_rad : ndarray
        Spring angles θ_i [rad] in (-π, π], shape (N,).
    deflection_m : ndarray
        Compressions [m], >= 0, shape (P, N) (P = number of broadcast points; (N,) for
        scalar inputs).

    Raises
    ------
    ValueError
        R <= 0, ``n_springs`` not an integer >= 8, non-finite positions, an unknown track.

    Examples
    --------
    >>> from suspopt.road import flat
    >>> theta, d = spring_deflections(flat(1.0), 0.5, 0.3 - 0.015)  # static, R = 0.3 m
    >>> int((d > 0).sum())  # springs with |θ| < arccos(0.285/0.3) = 18.2°: 37
    37
    """
    where = "spring_deflections"
    _check_profile(where, profile)
    R = positive(where, "radius_m", radius_m, unit="m")
    N = _check_n_springs(where, n_springs)
    z = profile.track(track)
    xs, zs = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(centre_z_m, dtype=float))
    scalar = xs.ndim == 0
    xs, zs = np.atleast_1d(xs).ravel(), np.atleast_1d(zs).ravel()
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(zs))):
        raise ValueError(f"{where}: x_m and centre_z_m must be finite [m].")
    dx = profile.dx_m
    theta, sin, cos = _springs(N)
    lower = cos > 1e-9
    zmax_grid, _ = _window(z, dx, R)
    u_c = (xs - profile.x[0]) / dx
    zmax = zmax_grid[np.clip(np.rint(u_c), 0, z.size - 1).astype(np.intp)]
    out = np.zeros((xs.size, N))
    per = max(1, _CHUNK_ELEMENTS // int(lower.sum()))
    for start in range(0, xs.size, per):
        sl = slice(start, start + per)
        out[sl, lower], _ = _deflections(
            z, dx, u_c[sl], zs[sl], zmax[sl], R, sin[lower], cos[lower]
        )
    return theta, (out[0] if scalar else out)
