"""Named linear state-space models and exact (AD) linearisation of any :class:`Model`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from .._numeric import dominant_index
from .validity import kinks

if TYPE_CHECKING:  # annotations only: linear/ needs no runtime import of models/
    from ..models.core import Model

__all__ = [
    "Mode",
    "StateSpace",
    "coordinates",
    "discretize",
    "linearize",
    "participation",
    "rate_name",
]


@dataclass(frozen=True)
class Mode:
    """One vibration mode of a linear model.

    Attributes
    ----------
    f_hz : float
        Undamped natural frequency |λ|/2π [Hz].
    damping_ratio : float
        -Re λ / |λ|.
    pole : complex
        The eigenvalue λ [rad/s] (upper half-plane for an oscillatory mode).
    shape : Mapping[str, complex]
        Eigenvector entries of the position co-ordinates (states ``q`` that have a
        ``q_dot``), scaled so the largest has magnitude 1 and phase 0.
    dominant : str
        The co-ordinate with the largest participation (within a relative 1e-6 of the
        largest, the first in state order); see :func:`participation`.
    participation : Mapping[str, float]
        Each co-ordinate's participation factor in the mode [-], those of at least 1 %,
        largest first (:func:`coordinates`, :func:`participation`).
    """

    f_hz: float
    damping_ratio: float
    pole: complex
    shape: Mapping[str, complex]
    dominant: str
    participation: Mapping[str, float]


def rate_name(state: str) -> str:
    """The name of a position state's rate, by the naming convention of every model.

    Parameters
    ----------
    state : str
        A position state's name (``z``, ``zu[FL]``).

    Returns
    -------
    str
        ``z_dot``, ``zu_dot[FL]``: the suffix ``_dot`` before any corner label.

    Examples
    --------
    >>> rate_name("z"), rate_name("zu[FL]")
    ('z_dot', 'zu_dot[FL]')
    """
    base, bracket, rest = state.partition("[")
    return f"{base}_dot{bracket}{rest}"


def coordinates(state_names: Sequence[str]) -> list[tuple[str, tuple[int, ...]]]:
    """The co-ordinates of a model: each position state with its rate, or a state alone.

    A position state ``q`` with its rate ``q_dot`` (:func:`rate_name`) is one
    co-ordinate (``zu[FL]`` with ``zu_dot[FL]``); a first-order state (a damper's
    ``z_bw``, a valve lag ``c_sa``) is one on its own.

    Parameters
    ----------
    state_names : sequence of str
        The model's states in order.

    Returns
    -------
    list of (str, tuple of int)
        Each co-ordinate's name (the position state's) and the indices of its states,
        in state order.

    Examples
    --------
    >>> coordinates(("zs", "zs_dot", "zu", "zu_dot", "z_bw"))
    [('zs', (0, 1)), ('zu', (2, 3)), ('z_bw', (4,))]
    """
    index = {n: i for i, n in enumerate(state_names)}
    rates = {rate_name(n) for n in state_names if rate_name(n) in index}
    out = []
    for i, n in enumerate(state_names):
        if n in rates:
            continue
        r = rate_name(n)
        out.append((n, (i, index[r]) if r in index else (i,)))
    return out


def participation(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of A and the participation factor of every state in every mode.

    Participation factors (Pérez-Arriaga, Verghese and Schweppe, 1982) do not depend on
    the units of the states. With A = V Λ V⁻¹, φ_k the k-th column of V (right
    eigenvector) and ψ_k the k-th row of V⁻¹ (left eigenvector, ψ_k φ_k = 1), state i
    takes part in mode k by

        p_ik = |φ_ik ψ_ki| / Σ_j |φ_jk ψ_kj|,

    a share in [0, 1] that sums to 1 over the states and is unchanged when a state is
    rescaled (metres to millimetres, radians to degrees). For an undamped mechanical
    system with a diagonal mass matrix M, K u = ω² M u, the participation of a
    co-ordinate (a position with its rate, summed) is m_j u_j² / Σ m_i u_i², the share
    of the mode's kinetic energy it carries.

    Parameters
    ----------
    A : ndarray
        The state matrix, shape (n, n).

    Returns
    -------
    lam : ndarray
        Eigenvalues [1/s], shape (n,).
    P : ndarray
        ``P[i, k]`` = |φ_ik ψ_ki| / Σ_j |φ_jk ψ_kj|, shape (n, n); each column sums to 1.

    Examples
    --------
    >>> lam, P = participation(np.array([[-1.0, 0.0], [0.0, -2.0]]))
    >>> P.tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    lam, _, P = _eig_participation(A)
    return lam, P


def _eig_participation(A) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues, right eigenvectors and participation factors of A."""
    lam, V = np.linalg.eig(np.asarray(A, dtype=float))
    P = np.abs(V * np.linalg.inv(V).T)
    return lam, V, P / P.sum(axis=0, keepdims=True)


def series_siso(sections) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of single-input single-output sections (a, b, c, d) in series.

    The first section's output feeds the second's input, and so on.
    """
    A, B = np.zeros((0, 0)), np.zeros((0, 1))
    C, D = np.zeros((1, 0)), np.ones((1, 1))
    for a, b, c, d in sections:
        a, b, c, d = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (a, b, c, d))
        n0, n1 = A.shape[0], a.shape[0]
        A_new = np.zeros((n0 + n1, n0 + n1))
        A_new[:n0, :n0] = A
        A_new[n0:, :n0] = b @ C
        A_new[n0:, n0:] = a
        A, B, C, D = A_new, np.vstack([B, b @ D]), np.hstack([d @ C, c]), d @ D
    return A, B, C, D


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Continuous-time linear model x' = A x + B v, y = C x + D v with named signals.

    The input vector v is the control inputs followed by the disturbances.

    Attributes
    ----------
    A, B, C, D : ndarray
        System matrices, shapes (n, n), (n, m), (p, n), (p, m), SI units.
    state_names, input_names, output_names : tuple of str
        Names of the states, inputs (controls then disturbances) and outputs.
    n_control : int
        How many of the inputs are control inputs (the rest are disturbances).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    n_control: int = 0

    def __post_init__(self) -> None:
        for f in "ABCD":
            object.__setattr__(self, f, _frozen(np.atleast_2d(getattr(self, f))))
        n, m, p = len(self.state_names), len(self.input_names), len(self.output_names)
        want = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
        for f, shape in want.items():
            arr = getattr(self, f)
            if arr.size == 0:
                object.__setattr__(self, f, _frozen(np.zeros(shape)))
            elif arr.shape != shape:
                raise ValueError(f"StateSpace: {f} must have shape {shape}; got {arr.shape}.")
            if not np.all(np.isfinite(getattr(self, f))):
                raise ValueError(f"StateSpace: {f} has non-finite entries.")
        object.__setattr__(self, "state_names", tuple(self.state_names))
        object.__setattr__(self, "input_names", tuple(self.input_names))
        object.__setattr__(self, "output_names", tuple(self.output_names))

    # ---------------------------------------------------------------- naming
    def _index(self, kind: str, which, where: str) -> tuple[list[int], bool]:
        names = self.input_names if kind == "input" else self.output_names
        if which is None:
            return list(range(len(names))), False
        single = isinstance(which, str)
        items = [which] if single else list(which)
        idx = []
        for it in items:
            if it not in names:
                raise ValueError(f"{where}: unknown {kind} {it!r}; available: {', '.join(names)}.")
            idx.append(names.index(it))
        return idx, single

    # ------------------------------------------------------------ frequency
    def freqresp(
        self,
        f_hz,
        input: str | Sequence[str] | None = None,
        output: str | Sequence[str] | None = None,
    ) -> np.ndarray:
        """Frequency response G(j 2π f) = C (j 2π f I - A)^-1 B + D.

        Parameters
        ----------
        f_hz : array_like
            Frequencies [Hz], finite and >= 0, shape (n_freq,).
        input, output : str or sequence of str, optional
            Channels by name (default: all).

        Returns
        -------
        ndarray of complex
            Shape (n_out, n_in, n_freq); when both ``input`` and ``output`` are single
            names, shape (n_freq,). Units: output unit per input unit.

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> H = car.linearize().freqresp([0.0, 1.0], input="zr", output="body_pos")
        >>> float(round(abs(H[0]), 12))
        1.0
        """
        f = np.asarray(f_hz, dtype=float).reshape(-1)
        if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
            raise ValueError("freqresp: f_hz must be a non-empty array of finite values >= 0 [Hz].")
        iin, s_in = self._index("input", input, "freqresp")
        iout, s_out = self._index("output", output, "freqresp")
        B = self.B[:, iin]
        C = self.C[iout, :]
        D = self.D[np.ix_(iout, iin)]
        n = self.A.shape[0]
        s = 2j * np.pi * f
        if n:
            G = self._modal_response(s, B, C)
            if G is None:  # defective or ill-conditioned modes: solve at every frequency
                M = s[:, None, None] * np.eye(n) - self.A  # (n_f, n, n)
                X = np.linalg.solve(M, np.broadcast_to(B, (f.size, *B.shape)))
                G = np.einsum("on,fni->oif", C, X)
            G = G + D[:, :, None]
        else:
            G = np.repeat(D[:, :, None].astype(complex), f.size, axis=2)
        if s_in and s_out:
            return G[0, 0]
        return G

    def _modal_response(self, s: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray | None:
        """C (sI - A)^-1 B by the eigen-decomposition A = V Λ V^-1.

        None when V is ill-conditioned (the caller then solves the linear systems).
        """
        lam, V = self._eig()
        if lam is None:
            return None
        CV = C @ V  # (p, n)
        VinvB = np.linalg.solve(V, B)  # (n, m)
        with np.errstate(divide="ignore", invalid="ignore"):
            R = 1.0 / (s[None, :] - lam[:, None])  # (n, n_f)
        X = VinvB[:, :, None] * R[:, None, :]  # (n, m, n_f)
        n, m, nf = X.shape
        X = X.reshape(n, m * nf)
        out = np.empty((C.shape[0], m * nf), dtype=complex)
        # products in blocks small enough for BLAS to stay single-threaded: a threaded
        # product spins on a loaded machine and is then 20x slower than this loop
        step = max(64, 65536 // max(1, n * C.shape[0]))
        for k in range(0, m * nf, step):
            out[:, k : k + step] = CV @ X[:, k : k + step]
        return out.reshape(C.shape[0], m, nf)

    def _eig(self):
        """Eigen-decomposition of A, cached; (None, None) when V is ill-conditioned."""
        return self._eig_cache

    @cached_property
    def _eig_cache(self):
        """``(lam, V)`` of A, or (None, None); a copy with the same A may be given it."""
        lam, V = np.linalg.eig(self.A)
        return (lam, V) if np.linalg.cond(V) < 1e8 else (None, None)

    def dcgain(
        self, input: str | Sequence[str] | None = None, output: str | Sequence[str] | None = None
    ) -> np.ndarray:
        """Static gain -C A^-1 B + D, the response at 0 Hz (real).

        Parameters
        ----------
        input, output : str or sequence of str, optional
            Input and output names, as in :meth:`freqresp` (default all).

        Returns
        -------
        ndarray
            Shape (n_out, n_in), or a 0-d array for single names. Units: output unit per
            input unit.

        Raises
        ------
        ValueError
            An unknown input or output name.
        """
        return self.freqresp([0.0], input, output).real[..., 0]

    # ----------------------------------------------------------------- modes
    def poles(self) -> np.ndarray:
        """Eigenvalues of A [rad/s], sorted by magnitude, shape (n,)."""
        lam = np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)
        return lam[np.lexsort((lam.imag, np.abs(lam)))]

    def _pole_pairs(self) -> np.ndarray:
        lam = self.poles()
        return lam[lam.imag >= -1e-12 * np.maximum(1.0, np.abs(lam))]

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequency |λ|/2π of each pole [Hz], one per conjugate pair.

        Sorted ascending. A real pole counts singly, as a first-order mode with damping
        ratio 1 (python-control's ``damp`` convention), so an overdamped mode shows as
        two real poles rather than one frequency with a ratio above 1.
        """
        return np.abs(self._pole_pairs()) / (2 * np.pi)

    def damping_ratios(self) -> np.ndarray:
        """Damping ratio -Re λ / |λ| of each pole, in the order of :meth:`natural_frequencies`."""
        lam = self._pole_pairs()
        mag = np.abs(lam)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 1.0)

    def modes(self) -> list[Mode]:
        """The modes, one per conjugate pair or real pole, sorted by natural frequency.

        Returns
        -------
        list of Mode
            Natural frequency, damping ratio, shape, dominant co-ordinate and
            participation factors of each; the shape lists the position co-ordinates
            (states ``q`` with a matching ``q_dot``, or all states when there are none).

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> [m.dominant for m in car.linearize().modes()]
        ['zs', 'zu']
        """
        lam, vec, P = _eig_participation(self.A)
        keep = lam.imag >= -1e-12 * np.maximum(1.0, np.abs(lam))
        names = self.state_names
        coords = coordinates(names)
        pos = [i for i, n in enumerate(names) if rate_name(n) in names]
        pos = pos or list(range(len(names)))
        out = []
        for k in np.flatnonzero(keep):
            v = vec[pos, k]
            j = dominant_index(v)
            v = v / v[j] if abs(v[j]) > 0 else v
            share = np.array([P[list(ix), k].sum() for _, ix in coords])
            order = np.argsort(-share, kind="stable")
            mag = abs(lam[k])
            out.append(
                Mode(
                    float(mag / (2 * np.pi)),
                    float(-lam[k].real / mag) if mag else 1.0,
                    complex(lam[k]),
                    {names[i]: complex(x) for i, x in zip(pos, v, strict=True)},
                    coords[dominant_index(share)][0],
                    {coords[i][0]: float(share[i]) for i in order if share[i] >= 0.01},
                )
            )
        return sorted(out, key=lambda m: (m.f_hz, m.dominant))

    def is_stable(self) -> bool:
        """Whether every pole has a negative real part."""
        return bool(np.all(self.poles().real < 0))

    # -------------------------------------------------------------- exports
    def to_scipy(self):
        """The same system as a ``scipy.signal.StateSpace``."""
        import scipy.signal

        return scipy.signal.StateSpace(self.A, self.B, self.C, self.D)

    def to_control(self):
        """The same system as a python-control ``StateSpace`` with the signal names.

        Needs the optional package ``control`` (``pip install control``).
        """
        try:
            import control
        except ImportError:
            raise ImportError(
                "StateSpace.to_control needs the optional package 'control' (pip install control)."
            ) from None
        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=list(self.output_names),
        )

    def bode(self, f_hz, input: str, output: str):
        """Magnitude [dB] and phase [deg] of one channel.

        For a displacement-to-displacement channel this is the transmissibility.

        Parameters
        ----------
        f_hz : array_like
            Frequencies [Hz], >= 0.
        input, output : str
            The channel.

        Returns
        -------
        mag_db, phase_deg : ndarray
            20 log10 |G| and the unwrapped phase of G, shape (n_freq,).

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> mag, ph = car.linearize().bode([0.0], "zr", "body_pos")
        >>> float(round(mag[0], 9)) + 0.0, float(round(ph[0], 9)) + 0.0  # + 0.0: no -0.0
        (0.0, 0.0)
        """
        if not (isinstance(input, str) and isinstance(output, str)):
            raise ValueError("bode: input and output must each be one signal name.")
        G = self.freqresp(f_hz, input, output)
        return 20 * np.log10(np.abs(G)), np.degrees(np.unwrap(np.angle(G)))

    def zeros(self, input: str, output: str) -> np.ndarray:
        """Transmission zeros of one channel [rad/s].

        The finite generalised eigenvalues of the Rosenbrock pencil
        [[A, b], [c, d]] - s [[I, 0], [0, 0]].

        Parameters
        ----------
        input, output : str
            The channel.

        Returns
        -------
        ndarray
            Complex zeros, sorted by magnitude.

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> z = car.linearize().zeros("zr", "body_pos")
        >>> float(round(abs(z[0]), 6))  # ks / cs
        10.666667
        """
        (i,), _ = self._index("input", [input], "zeros")
        (o,), _ = self._index("output", [output], "zeros")
        n = self.A.shape[0]
        M = np.block([[self.A, self.B[:, [i]]], [self.C[[o], :], self.D[[o]][:, [i]]]])
        N = np.zeros_like(M)
        N[:n, :n] = np.eye(n)
        z = scipy.linalg.eigvals(M, N)
        z = z[np.isfinite(z)]
        return z[np.lexsort((z.imag, np.abs(z)))]

    def subsystem(
        self, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
    ) -> StateSpace:
        """The system restricted to the named inputs and outputs (states kept).

        Parameters
        ----------
        inputs, outputs : sequence of str, optional
            Input and output names to keep (default all). Outputs keep the order given;
            inputs too, except that the kept control inputs come before the kept
            disturbances (the convention of every ``StateSpace``).

        Returns
        -------
        StateSpace

        Raises
        ------
        ValueError
            An unknown input or output name.
        """
        iin, _ = self._index("input", inputs, "subsystem")
        iout, _ = self._index("output", outputs, "subsystem")
        iin = [i for i in iin if i < self.n_control] + [i for i in iin if i >= self.n_control]
        n_ctrl = sum(1 for i in iin if i < self.n_control)
        return StateSpace(
            self.A,
            self.B[:, iin],
            self.C[iout, :],
            self.D[np.ix_(iout, iin)],
            self.state_names,
            tuple(self.input_names[i] for i in iin),
            tuple(self.output_names[i] for i in iout),
            n_ctrl,
        )

    def __repr__(self) -> str:
        from .._html import short_list

        return (
            f"StateSpace(states={short_list(self.state_names)}, "
            f"inputs={short_list(self.input_names)}, outputs={short_list(self.output_names)})"
        )

    def _repr_html_(self) -> str:
        """The notebook view: sizes, stability, the modes, the signal names."""
        from .. import _html as h

        n, m, p = len(self.state_names), len(self.input_names), len(self.output_names)
        modes = self.modes()
        stable = "stable" if self.is_stable() else "not asymptotically stable"
        return h.document(
            "StateSpace",
            h.line(
                f"states: {n}, inputs: {m} ({self.n_control} control, {m - self.n_control} "
                f"road), outputs: {p}; {stable}"
            ),
            h.table(
                ["mode", "frequency [Hz]", "damping ratio [-]", "pole [rad/s]", "dominant"],
                [
                    [i + 1, md.f_hz, md.damping_ratio, md.pole, md.dominant]
                    for i, md in enumerate(modes)
                ],
                caption="modes",
            ),
            h.names("states", self.state_names),
            h.names("control inputs", self.input_names[: self.n_control]),
            h.names("road inputs", self.input_names[self.n_control :]),
            h.details(f"outputs ({p})", h.names("outputs", self.output_names), open=p <= 12),
        )

    def plot(self, ax=None, *, input=None, output=None, f_hz=None, **line_kwargs):
        """Magnitude of one transfer function against frequency.

        Drawn by :func:`~suspopt.plotting.plot_bode`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure is made when None.
        input : str, optional
            The input (default: the first road input, else the first input).
        output : str, optional
            The output (default: ``body_acc`` when there is one, else the first output).
        f_hz : array_like, optional
            Frequencies [Hz], > 0 (default 400 points from 0.1 to 100 Hz, log-spaced).
        **line_kwargs
            Passed to :func:`suspopt.plotting.plot_bode` (``label``, ``color``...).

        Returns
        -------
        matplotlib.axes.Axes
            The line's data are ``f_hz`` and ``abs(self.freqresp(f_hz, input, output))``.

        Raises
        ------
        ValueError
            An unknown channel name, or frequencies that are not finite and > 0.

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> from suspopt.plotting import subplots
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> fig, (ax,) = subplots()
        >>> car.linearize().plot(ax, output="susp_defl").get_ylabel()
        '|susp_defl / zr| [m/m]'
        """
        from ..plotting import plot_bode

        if input is None:
            if not self.input_names:
                raise ValueError("StateSpace.plot: the system has no inputs to plot from.")
            input = self.input_names[min(self.n_control, len(self.input_names) - 1)]
        if output is None:
            if not self.output_names:
                raise ValueError("StateSpace.plot: the system has no outputs to plot.")
            output = "body_acc" if "body_acc" in self.output_names else self.output_names[0]
        if f_hz is None:
            f_hz = np.logspace(-1.0, 2.0, 400)
        return plot_bode(self, f_hz, input=input, output=output, ax=ax, **line_kwargs)


def linearize(
    model: Model,
    x=None,
    u=None,
    w=None,
    params: Mapping[str, float] | None = None,
    *,
    allow_kinks: bool = False,
) -> StateSpace:
    """Exact linearisation of ``model`` by CasADi's algorithmic differentiation.

    Parameters
    ----------
    model : Model
        Any suspopt model.
    x, u, w : array_like or dict, optional
        Operating point (by position or by name). ``x`` defaults to the static
        equilibrium for the given ``u`` and ``w`` (the origin for zero inputs).
    params : dict, optional
        Parameter values overriding the model's defaults.
    allow_kinks : bool
        False (default): raise where a component law has no derivative at the operating
        point (a jump such as an ideal sign, a kink such as a bilinear damper at v = 0;
        see :func:`suspopt.linear.validity.kinks`). True: return the Jacobian that
        algorithmic differentiation gives there (one side's slope, or zero at a jump),
        for analyses whose result does not depend on that slope (the invariant points).

    Returns
    -------
    StateSpace
        Inputs: control inputs, then disturbances.

    Raises
    ------
    ValueError
        The operating point or parameters are invalid, the Jacobian is not finite, or
        (unless ``allow_kinks``) the model has no derivative at the operating point.

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> linearize(car).input_names
    ('zr', 'zr_dot')
    """
    where = f"{model.name}.linearize"
    uu = model.vector("u", u, where=where)
    ww = model.vector("w", w, where=where)
    pp = model.param_values(params, where=where)
    xx = model.equilibrium(uu, ww, params) if x is None else model.vector("x", x, where=where)
    A, Bu, Bw, C, Du, Dw = (np.array(m, dtype=float) for m in model.jacobians(xx, uu, ww, pp))
    bad = [
        n
        for n, m in zip("A Bu Bw C Du Dw".split(), (A, Bu, Bw, C, Du, Dw), strict=True)
        if not np.all(np.isfinite(m))
    ]
    if bad:
        raise ValueError(
            f"{where}: the Jacobian ({', '.join(bad)}) is not finite at this operating point; "
            "a component law is not differentiable there (choose another x, u, w)."
        )
    broken = [] if allow_kinks else kinks(model, xx, uu, ww, pp, (A, Bu, Bw, C, Du, Dw))
    if broken:
        shown = "; ".join(broken[:3]) + ("; ..." if len(broken) > 3 else "")
        law = f" ({model.smoothing})" if model.smoothing else ""
        raise ValueError(
            f"{where}: the model has no derivative at this operating point ({shown}): a "
            f"component law jumps or bends there{law}, such as an ideal sign "
            "(Coulomb with v_eps = 0) or a bilinear damper at v = 0, and its Jacobian "
            "describes neither side. For a road response use "
            "suspopt.linear.equivalent_linearisation; for a small-signal model use a smooth "
            "law (Coulomb v_eps > 0) or another operating point."
        )
    n, m_u, m_w, p = model.nx, model.nu, model.nw, model.ny
    B = np.hstack([Bu.reshape(n, m_u), Bw.reshape(n, m_w)])
    D = np.hstack([Du.reshape(p, m_u), Dw.reshape(p, m_w)])
    return StateSpace(
        A.reshape(n, n),
        B,
        C.reshape(p, n),
        D,
        model.state_names,
        model.input_names + model.disturbance_names,
        model.output_names,
        m_u,
    )


def discretize(A: np.ndarray, B_zoh: np.ndarray, B_foh: np.ndarray, h: float):
    """Exact discretisation with a zero-order hold on some inputs and a first-order hold on others.

    For x' = A x + Bz u + Bf w with u constant and w linear over [0, h]:
    x(h) = Φ x(0) + Γz u + Γ0 w(0) + Γ1 (w(h) - w(0)), all from one matrix exponential
    (Van Loan's block form).

    Parameters
    ----------
    A : ndarray
        State matrix, shape (n, n).
    B_zoh : ndarray
        Input matrix of the zero-order-hold inputs, shape (n, mu).
    B_foh : ndarray
        Input matrix of the first-order-hold inputs, shape (n, mw).
    h : float
        Sample interval [s], > 0.

    Returns
    -------
    Phi, Gz, G0, G1 : ndarray
        Shapes (n, n), (n, mu), (n, mw), (n, mw).

    Examples
    --------
    >>> import numpy as np
    >>> Phi, Gz, G0, G1 = discretize(np.array([[-1.0]]), np.ones((1, 1)), np.ones((1, 1)), 0.1)
    >>> round(float(Phi[0, 0]), 6)
    0.904837
    """
    n = A.shape[0]
    mz, mf = B_zoh.shape[1], B_foh.shape[1]
    k = n + mz + 2 * mf
    M = np.zeros((k, k))
    M[:n, :n] = A * h
    M[:n, n : n + mz] = B_zoh * h
    M[:n, n + mz : n + mz + mf] = B_foh * h
    M[n + mz : n + mz + mf, n + mz + mf :] = np.eye(mf)
    E = scipy.linalg.expm(M)
    Phi = E[:n, :n]
    Gz = E[:n, n : n + mz]
    G0 = E[:n, n + mz : n + mz + mf]
    G1 = E[:n, n + mz + mf :]
    return Phi, Gz, G0, G1
