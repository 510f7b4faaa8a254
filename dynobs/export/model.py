"""A saved observer or controller, ready to run: estimate a record, stream samples, hand it on.

:func:`load_observer` reads ``observer.nc`` (:mod:`dynobs.export.format`) into an
:class:`ExportedObserver`; :func:`load_controller` reads ``controller.nc`` into an
:class:`ExportedController`. Both march exactly the equations of the run that wrote them,
with its conventions: Y_e(n) is the estimate of Y(n) from s(n0), ..., s(n-1) (the observer
(4.3) has no direct term) and the march starts from Y_e(n0) = 0.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dynobs.data.cache import atomic_path
from dynobs.observer import run_observer

from . import format as fmt


@dataclass(frozen=True)
class Estimate:
    """The observer's estimate over a record.

    Attributes
    ----------
    t : (n_time,) ndarray
        Times of the samples, t0 + n dt.
    Y_e : (k, n_time) ndarray
        Estimated POD coefficients (Eq. 4.3); column n pairs with s(n), from s up to n - 1.
    E_e : (n_time,) ndarray
        Estimated energy Y_e^T Y_e (§4.5).
    fields_t : (n_fields,) ndarray
        Times of the reconstructed fields (empty if none were asked for).
    fields : (n_fields, n_component, *grid) ndarray or None
        V_e = Phi Y_e at ``fields_t`` (Eq. 4.2b).
    """

    t: np.ndarray
    Y_e: np.ndarray
    E_e: np.ndarray
    fields_t: np.ndarray
    fields: np.ndarray | None


class _Saved:
    """What observers and controllers share: matrices, the POD basis, dt, names, MATLAB export."""

    def __init__(self, contents: fmt.Contents) -> None:
        self.contents = contents
        m = contents.matrices
        # the run's A~_s = (C^-T (C A)^T)^T is Fortran-ordered; the same layout gives the same BLAS
        # summation order in A~_s @ Y_e, so that the march repeats the run's own estimate bit for bit
        self.A_s = np.asfortranarray(m["A_s"])
        self.L = m["L"]
        self.C = m["C"]
        self.A_w = m["A_w"]
        self.basis = contents.basis
        self.dt = float(contents.dt)
        self.sensor_names = list(contents.names.get("sensor", ["s"]))
        self.sensor_x = contents.sensor_x
        self.attrs = dict(contents.attrs)
        for a in (self.A_s, self.L, self.C, self.A_w, *contents.matrices.values()):
            a.flags.writeable = False  # the saved model: step's buffers are built from these once

    @property
    def k(self) -> int:
        """Number of POD modes (the observer's order)."""
        return int(self.A_s.shape[0])

    def _basis(self) -> fmt.Basis:
        if self.basis is None:
            raise ValueError(f"{self.attrs.get('path', 'the file')}: holds no POD modes (the run had "
                             "tracking.observer_modes=false); the fields need them")
        return self.basis

    @property
    def modes(self) -> np.ndarray:
        """Phi, (n_space, k): the POD modes as snapshot vectors (component-major, grid in C order)."""
        return self._basis().modes

    @property
    def weights(self) -> np.ndarray:
        """(n_space,) quadrature weights of the energy inner product."""
        return self._basis().weights

    @property
    def config(self) -> str:
        """The config of the run that identified it (YAML text)."""
        return str(self.attrs.get("config", ""))

    def field(self, Y_e: np.ndarray) -> np.ndarray:
        """V_e = Phi Y_e on the grid (Eq. 4.2b): (k,) -> (n_component, *grid); (k, n) -> (n, n_component, *grid)."""
        b = self._basis()
        Y_e = np.asarray(Y_e, dtype=float)
        shape = (len(b.components), *b.shape)
        V = b.modes @ Y_e  # Eq. (4.2b)
        if Y_e.ndim == 1:
            return V.reshape(shape)
        return np.moveaxis(V.reshape(*shape, Y_e.shape[1]), -1, 0)

    def _mat_common(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "A_s": self.A_s, "L": self.L, "C": self.C, "A_w": self.A_w, "dt": self.dt, "k": self.k,
            "sensor_name": np.array(self.sensor_names, dtype=object), "sensor_x": self.sensor_x,
            "config": self.config, "format": self.contents.kind, "format_version": fmt.FORMAT_VERSION,
        }
        b = self.basis
        if b is not None:
            out.update({"modes": b.modes, "weights": b.weights[:, None],
                        "grid_shape": np.array([len(b.components), *b.shape], dtype=float),
                        "components": np.array(list(b.components), dtype=object),
                        "grid_dims": np.array(list(b.dims), dtype=object)})
            for name, v in b.coords.items():
                out[f"coord_{name}"] = np.asarray(v, float)
            if b.eigenvalues is not None:
                out["eigenvalues"] = b.eigenvalues
        return out

    def _savemat(self, path: Path | str, variables: dict[str, Any]) -> Path:
        import scipy.io

        path = Path(path)
        with atomic_path(path, ".mat") as tmp:
            scipy.io.savemat(tmp, variables, do_compression=False, oned_as="column")
        return path

    def _check_signal(self, s: Any, what: str) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if s.ndim != 1:
            raise ValueError(f"{what} must be one signal of shape (n_time,), got shape {s.shape}")
        if not np.all(np.isfinite(s)):
            raise ValueError(f"{what} holds NaN or Inf at sample {int(np.flatnonzero(~np.isfinite(s))[0])}")
        return s


class ExportedObserver(_Saved):
    """The dynamic observer (4.3) of a run, read from ``observer.nc``.

    Attributes
    ----------
    A_s : (k, k), L : (k, 1), C : (1, k), A_w : (k, k) ndarray
        A~_s, L~ (4.3), C~ (4.6), A~_w (4.8).
    C_exact : (1, k) ndarray or None
        C~_exact (4.5) where the run knew the sensor functional.
    basis : dynobs.export.format.Basis or None
        The POD modes on the dataset's grid and their weights (None if the run had
        ``tracking.observer_modes=false``: then :meth:`field` raises).
    dt : float
    sensor_names : list of str
    sensor_x : (1,) ndarray
    attrs : dict
        ``config`` (YAML), ``learn_content_id``, ``test_content_id``, ``solver``, ``path``, ...
    """

    def __init__(self, contents: fmt.Contents) -> None:
        super().__init__(contents)
        self.C_exact = contents.matrices.get("C_exact")
        # step's buffers: z = [Y_e(n); s(n)], so that (4.3) is one product [A~_s L~] z into a preallocated buffer
        self._M = np.ascontiguousarray(np.hstack([self.A_s, self.L]))
        z, nz = np.zeros(self.k + 1), np.zeros(self.k + 1)
        self._now, self._next = (z, z[: self.k], nz[: self.k]), (nz, nz[: self.k], z[: self.k])
        self._dot = np.dot
        self.reset()

    # ---- a whole record ----------------------------------------------------------------------------

    def estimate(self, s: Any, *, y0: np.ndarray | None = None, t0: float = 0.0,
                 fields_at: Any = ()) -> Estimate:
        """March (4.3) over the record ``s`` from Y_e(0) = y0 (default 0).

        Parameters
        ----------
        s : (n_time,) array_like
            The input sensor, sampled every ``dt``; s[0] is the observer's first sample.
        y0 : (k,) ndarray, optional
        t0 : float
            Time of s[0].
        fields_at : sequence of float
            Times at which the field V_e = Phi Y_e (4.2b) is returned (nearest sample).

        Returns
        -------
        Estimate
            Y_e (k, n_time) with Y_e[:, 0] = y0, identical to the run's own march
            (:func:`dynobs.observer.run_observer`), and E_e = sum of squares of Y_e.
        """
        s = self._check_signal(s, "the sensor record s")
        Y_e = run_observer(self.A_s, self.L, s, y0)  # Eq. (4.3)
        t = t0 + self.dt * np.arange(s.size)
        idx = [_index_of(t, tt, self.dt) for tt in np.atleast_1d(np.asarray(fields_at, float))]
        fields = self.field(Y_e[:, idx]) if idx else None
        return Estimate(t, Y_e, (Y_e**2).sum(axis=0), t[idx] if idx else np.empty(0), fields)

    # ---- one sample at a time ----------------------------------------------------------------------

    def reset(self, y0: np.ndarray | None = None) -> None:
        """Restart the stream from Y_e = y0 (default 0)."""
        y = np.zeros(self.k) if y0 is None else np.asarray(y0, dtype=float)
        if y.shape != (self.k,):
            raise ValueError(f"y0 must have shape ({self.k},), got {y.shape}")
        z, head, _ = self._now
        head[:] = y
        z[-1] = 0.0

    @property
    def state(self) -> np.ndarray:
        """The current Y_e: the estimate for the next sample to be passed to :meth:`step` (a copy)."""
        return self._now[1].copy()

    def step(self, s_n: float, field: bool = False) -> tuple:
        """Take the sample s(n): return the estimate at n and advance the observer to n + 1.

        Returns ``(Y_e(n), E_e(n))``, or ``(Y_e(n), E_e(n), V_e(n))`` with ``field=True``:
        Y_e(n) (k,) is the estimate of Y(n) from s up to n - 1 (what :meth:`estimate` gives in
        column n; a new array each call), E_e(n) = Y_e(n)^T Y_e(n) and V_e(n) = Phi Y_e(n)
        (4.2b) on the grid. Then Y_e(n+1) = A~_s Y_e(n) + L~ s(n) (Eq. 4.3), as the single
        product [A~_s L~] [Y_e(n); s(n)] into a preallocated buffer (it agrees with
        :meth:`estimate` to rounding, ~1e-15 relative: the sum runs in another order). ``s_n``
        is not checked, for speed: a NaN sample makes every later estimate NaN (:meth:`reset`).
        """
        now = self._now
        z, head, next_head = now
        z[-1] = s_n
        self._dot(self._M, z, out=next_head)  # Eq. (4.3)
        self._now, self._next = self._next, now
        y = head.copy()
        if field:
            return y, float(self._dot(y, y)), self.field(y)
        return y, float(self._dot(y, y))

    # ---- handing it on -----------------------------------------------------------------------------

    def to_control(self):
        """The observer as a python-control discrete :class:`control.StateSpace` (dt = the data's).

        State Y_e (k), input s, outputs Y_e: x(n+1) = A~_s x(n) + L~ s(n), y(n) = x(n) (4.3).
        The energy E_e = y^T y is quadratic and so not an output; take it from the outputs.
        ``control.forced_response(sys, T, s)`` with T = n dt reproduces :meth:`estimate`.
        """
        import control

        k = self.k
        states = [f"Y_e[{i}]" for i in range(1, k + 1)]
        return control.ss(self.A_s, self.L, np.eye(k), np.zeros((k, self.L.shape[1])), self.dt,
                          inputs=self.sensor_names, outputs=states, states=states, name="observer")

    def to_mat(self, path: Path | str) -> Path:
        """Write the observer as a MATLAB ``.mat`` (v5) file, variables named as in [1].

        ``A_s``, ``L``, ``C`` (4.6), ``C_exact`` (4.5, where known), ``A_w`` (4.8), ``modes``
        (n_space, k; Phi of 4.2b, snapshot vectors component-major with the grid in C order,
        so in MATLAB ``permute(reshape(modes(:, i), flip(grid_shape)), numel(grid_shape):-1:1)``
        is mode i on (component, *grid)), ``weights`` (n_space, 1), ``eigenvalues``,
        ``grid_shape``, ``grid_dims``, ``components``, ``coord_<dim>``, ``dt``, ``k``,
        ``sensor_name``, ``sensor_x``, ``config`` (YAML), ``format``, ``format_version``.
        In MATLAB: ``Ye(:, n+1) = A_s * Ye(:, n) + L * s(n)``.
        """
        v = self._mat_common()
        if self.C_exact is not None:
            v["C_exact"] = self.C_exact
        return self._savemat(path, v)


class ExportedController(_Saved):
    """The observer-based controller of §6 of [1], read from ``controller.nc``.

    u(n) = K Y_e(n), Y_e(n+1) = A~_s Y_e(n) + L~ s(n) + B~_u u(n) (6.1), Y_e(n0) = 0.

    Attributes
    ----------
    A_s, L, B_u, K, C, C_p, A_w : ndarray
        (k, k), (k, 1), (k, 1), (1, k), (1, k), (1, k), (k, k).
    actuator_names, downstream_names : list of str
    """

    def __init__(self, contents: fmt.Contents) -> None:
        super().__init__(contents)
        m = contents.matrices
        self.B_u, self.K, self.C_p = m["B_u"], m["K"], m["C_p"]
        self.actuator_names = list(contents.names.get("actuator", ["u"]))
        self.downstream_names = list(contents.names.get("downstream", ["cp"]))
        self._Lv, self._Bv, self._Kv = self.L[:, 0].copy(), self.B_u[:, 0].copy(), self.K[0].copy()
        self.reset()

    def reset(self, y0: np.ndarray | None = None) -> None:
        """Restart from Y_e = y0 (default 0)."""
        y = np.zeros(self.k) if y0 is None else np.array(y0, dtype=float)
        if y.shape != (self.k,):
            raise ValueError(f"y0 must have shape ({self.k},), got {y.shape}")
        self._y = y

    def step(self, s_n: float) -> tuple[float, np.ndarray]:
        """Take s(n): return (u(n), Y_e(n)) with u(n) = K Y_e(n), and advance by (6.1)."""
        y = self._y
        un = float(self._Kv @ y)
        self._y = self.A_s @ y + self._Lv * s_n + self._Bv * un  # Eq. (6.1)
        return un, y

    def run(self, s: Any) -> tuple[np.ndarray, np.ndarray]:
        """The controller driven by the record ``s`` (the controlled flow's sensor) from Y_e = 0.

        Returns u (n_time,) and Y_e (k, n_time), in the loop's order (u(n) = K Y_e(n) first).
        """
        s = self._check_signal(s, "the sensor record s")
        u = np.empty(s.size)
        Y = np.empty((self.k, s.size))
        x = np.zeros(self.k)
        A_s, L, B_u, K = self.A_s, self._Lv, self._Bv, self._Kv
        for n in range(s.size):
            un = K @ x  # u(n) = K Y_e(n)
            u[n] = un
            Y[:, n] = x
            x = A_s @ x + L * s[n] + B_u * un  # Eq. (6.1)
        return u, Y

    def to_control(self):
        """The controller from s to u as a python-control discrete :class:`control.StateSpace`.

        State Y_e, input s, output u: x(n+1) = (A~_s + B~_u K) x(n) + L~ s(n), u(n) = K x(n),
        i.e. (6.1) with the loop u = K Y_e closed inside; dt = the data's. Its sign is the
        paper's (u = +K x), so it is connected to the plant with positive feedback.
        """
        import control

        states = [f"Y_e[{i}]" for i in range(1, self.k + 1)]
        return control.ss(self.A_s + self.B_u @ self.K, self.L, self.K, np.zeros((1, 1)), self.dt,
                          inputs=self.sensor_names, outputs=self.actuator_names, states=states, name="controller")

    def to_mat(self, path: Path | str) -> Path:
        """MATLAB ``.mat`` (v5): the variables of :meth:`ExportedObserver.to_mat` (without
        ``C_exact``) and ``B_u``, ``K``, ``C_p``, ``actuator_name``."""
        v = self._mat_common()
        v.update({"B_u": self.B_u, "K": self.K, "C_p": self.C_p,
                  "actuator_name": np.array(self.actuator_names, dtype=object)})
        return self._savemat(path, v)


def _index_of(t: np.ndarray, tt: float, dt: float) -> int:
    n = int(round((tt - float(t[0])) / dt))
    if not 0 <= n < t.size:
        raise ValueError(f"fields_at={tt:g} lies outside the record t in [{t[0]:g}, {t[-1]:g}]")
    return n


def load_observer(path: Path | str) -> ExportedObserver:
    """Read ``observer.nc`` (:mod:`dynobs.export.format`).

    Raises ``ValueError`` (``FileNotFoundError``) naming the file, the variable and the problem.
    """
    return ExportedObserver(fmt.read(path, fmt.OBSERVER_FORMAT))


def load_controller(path: Path | str) -> ExportedController:
    """Read ``controller.nc`` (:mod:`dynobs.export.format`).

    Raises ``ValueError`` (``FileNotFoundError``) naming the file, the variable and the problem.
    """
    return ExportedController(fmt.read(path, fmt.CONTROLLER_FORMAT))
