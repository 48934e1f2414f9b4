"""The optimisation problem: bounds of the spherical encoding and the batch cost."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numba
import numpy as np

from uavcore.errors import InvalidOptionError, NonFiniteCostWarning
from uavcore.model import _kernels as K
from uavcore.model.instance import Instance
from uavcore.model.objective import uav_objective
from uavcore.model.options import FAITHFUL, P_JPEN, ModelOptions
from uavcore.optim.ops.linalg import norm2
from uavcore.optim.problems import CompiledObjective

__all__ = ["TERM_NAMES", "Problem"]

TERM_NAMES = ("F1_length", "F2_threat", "F3_altitude", "F4_smoothness")
"""Names of the four (unweighted) cost terms returned by :meth:`Problem.breakdown`."""

# Below this batch size the serial kernel is used. Measured on the 2-core dev machine
# (OpenMP layer): 100-200 rows ran 70x *slower* in parallel (thread hand-off dominates
# and collapses when a core is busy), 500 rows 0.9-2x, 1000 rows 1.5-1.9x faster.
_PARALLEL_MIN_BATCH = 1000


class Problem:
    """UAV path planning on one instance with ``n_waypoints`` free waypoints.

    The decision vector has dimension ``3 n`` and is interleaved
    ``[r1, psi1, phi1, r2, psi2, phi2, ...]`` (docs/cost-model.md) with bounds
    ``r in [0, 2 |goal - start| / n]``, ``psi in [-pi/4, pi/4]``,
    ``phi in [phi0 - pi/4, phi0 + pi/4]``, ``phi0 = atan2(dy, dx)``.

    Args:
        instance: the terrain, threats and endpoints.
        n_waypoints: number of free waypoints n (the study's DV: 5, 10, 15, 20).
        options: model options (default: the faithful benchmark cost).
        parallel: evaluate batches of 1000 rows or more on all Numba threads (``numba.set_num_threads``
            limits them; with one thread the serial kernel is used). Results do not depend on it.
        device: ``"cpu"`` (the Numba kernels) or ``"cuda"``: :meth:`evaluate` and
            :meth:`breakdown` run on the GPU with ``numba.cuda`` (the same per-row code compiled
            for the device; for large batches; up to 64 waypoints and 256 threats). ``decode``
            and ``kernel_args`` stay on the CPU.

    Raises:
        InvalidOptionError: a bad ``n_waypoints`` or ``device``, or ``device="cuda"`` without
            a usable GPU.
        TypeError: ``instance`` is not an :class:`Instance`.

    Example:
        >>> import numpy as np, uavcore
        >>> prob = uavcore.Problem(uavcore.load_instance(0), 5)
        >>> X = np.random.default_rng(1).uniform(prob.lower, prob.upper, (4, prob.dim))
        >>> prob.evaluate(X).shape
        (4,)
    """

    def __init__(self, instance: Instance, n_waypoints: int, options: ModelOptions | None = None,
                 *, parallel: bool = True, device: str = "cpu") -> None:
        if not isinstance(instance, Instance):
            msg = f"instance must be a uavcore Instance, got {type(instance).__name__}"
            raise TypeError(msg)
        if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, (int, np.integer)) or n_waypoints < 1:
            msg = f"n_waypoints must be a positive integer, got {n_waypoints!r}"
            raise InvalidOptionError(msg)
        if device not in ("cpu", "cuda"):
            msg = f"device must be 'cpu' or 'cuda', got {device!r}"
            raise InvalidOptionError(msg)
        if device == "cuda":
            from uavcore.model import _cuda

            if not _cuda.available():
                msg = "device='cuda' needs a CUDA GPU (numba.cuda.is_available() is False); use device='cpu'"
                raise InvalidOptionError(msg)
            try:
                _cuda.check_size(int(n_waypoints) + 2, instance.n_threats)
            except ValueError as exc:
                raise InvalidOptionError(str(exc)) from None
        self.device = device
        self._gpu: tuple | None = None
        self.instance = instance
        self.n_waypoints = int(n_waypoints)
        self.options = options if options is not None else FAITHFUL
        self.parallel = parallel
        self.dim = 3 * self.n_waypoints
        s, g = instance.start, instance.goal
        r_max = 2.0 * float(norm2(np.asarray(g - s, dtype=np.float64))) / self.n_waypoints
        phi0 = math.atan2(g[1] - s[1], g[0] - s[0])
        half = math.pi if self.options.free_heading else math.pi / 4  # extended: any heading (docs/route-oracle.md)
        lo = np.tile([0.0, -math.pi / 4, phi0 - half], self.n_waypoints)
        hi = np.tile([r_max, math.pi / 4, phi0 + half], self.n_waypoints)
        lo.setflags(write=False)
        hi.setflags(write=False)
        self.lower: np.ndarray = lo
        self.upper: np.ndarray = hi
        xmin, xmax, ymin, ymax = instance.limits
        self.params = self.options.pack(
            xmin=xmin, xmax=xmax, ymin=ymin, ymax=ymax, zmin=instance.zmin, zmax=instance.zmax,
            drone_size=instance.drone_size, danger_dist=instance.danger_dist, j_pen=instance.j_pen,
        )
        self.j_pen = float(self.params[P_JPEN])
        self._H = np.ascontiguousarray(instance.H, dtype=np.float64)
        self._threats = np.ascontiguousarray(instance.threats, dtype=np.float64)
        self._heights = np.ascontiguousarray(instance.threat_heights, dtype=np.float64)
        self._start = np.ascontiguousarray(instance.start, dtype=np.float64)
        self._goal = np.ascontiguousarray(instance.goal, dtype=np.float64)
        self._no_terms = np.empty((0, 4))

    # ---------------------------------------------------------------- helpers
    @property
    def name(self) -> str:
        """``"<instance id>@DV<n>"``."""
        return f"{self.instance.id}@DV{self.n_waypoints}"

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """``(H, start, goal, threats, heights, params)`` for :func:`_kernels.cost_one` in Numba code."""
        return self._H, self._start, self._goal, self._threats, self._heights, self.params

    def compiled_objective(self) -> CompiledObjective:
        """The cost as Numba kernels for the optimizers' compiled drivers (NM, exact SPSO, the
        compiled local search): :mod:`uavcore.model.objective` on :attr:`kernel_args`.

        Always the CPU kernels, also with ``device="cuda"`` (the drivers evaluate one point
        at a time). Every call returns its own scratch buffers (a run's driver owns them).
        """
        return uav_objective(self.kernel_args, self.dim)

    def describe(self, x: np.ndarray) -> dict[str, Any]:
        """What an optimizer's result carries about its best point ``x[dim]``
        (:attr:`uavcore.OptimizeResult.extra`; not counted as evaluations).

        Returns:
            ``breakdown``: the four unweighted terms (:meth:`breakdown`, float64 ``[4]``);
            ``collisions``: the collision count (:meth:`collisions`; the result is feasible
            when it is 0); ``j_pen``: the collision penalty; ``summary``: the terms as one
            line of text (printed by ``str(result)``).

        Raises:
            ValueError: ``x`` is not ``(dim,)`` (or ``(1, dim)``).
        """
        X = self._as_batch(x)
        if X.shape[0] != 1:
            msg = f"describe takes one point, got {X.shape[0]}"
            raise ValueError(msg)
        b = self.breakdown(X)[0]
        return {
            "breakdown": b,
            "collisions": int(self.collisions(X)[0]),
            "j_pen": self.j_pen,
            "summary": (f"F1 length = {b[0]:.4f}, F2 threat = {b[1]:.4f}, F3 altitude = {b[2]:.4f}, "
                        f"F4 smoothness = {b[3]:.4f}"),
        }

    def _as_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.dim:
            msg = f"X must have shape (pop, {self.dim}) for {self.n_waypoints} waypoints, got {X.shape}"
            raise ValueError(msg)
        return np.ascontiguousarray(X)

    def _run(self, X: np.ndarray, terms: np.ndarray) -> np.ndarray:
        out = np.empty(X.shape[0])
        if self.device == "cuda":
            from uavcore.model import _cuda

            if self._gpu is None:  # upload the terrain and the constants once
                self._gpu = _cuda.prepare(*self.kernel_args)
            _cuda.cost_batch(X, self._gpu, out, terms)
            return out
        # numba.set_num_threads(1) (e.g. in the workers of a process pool) selects the serial
        # kernel: the parallel one would only add its scheduling overhead
        use_parallel = self.parallel and X.shape[0] >= _PARALLEL_MIN_BATCH and numba.get_num_threads() > 1
        fn = K.cost_batch_parallel if use_parallel else K.cost_batch_serial
        fn(X, self._H, self._start, self._goal, self._threats, self._heights, self.params, out, terms)
        return out

    # ---------------------------------------------------------------- public API
    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Total cost of each row of ``X[pop, dim]`` (a 1-D ``x`` is one row) -> ``f[pop]``.

        A row holding a NaN or an infinity (or a NaN cost, e.g. ``0 * inf`` with a zero weight
        and ``j_pen = inf``) costs ``+inf``, with a :class:`NonFiniteCostWarning`.

        Raises:
            ValueError: ``X`` is not ``(pop, dim)`` (or ``(dim,)``).
        """
        return self._evaluate(X, 3)[0]

    def evaluate_min(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        """:meth:`evaluate` and the smallest cost (``+inf`` for no rows), from one reduction that
        also finds the NaNs: the evaluator's fast path (a fresh array each call)."""
        return self._evaluate(X, 3)

    def _evaluate(self, X: np.ndarray, stacklevel: int) -> tuple[np.ndarray, float]:
        X = self._as_batch(X)
        f = self._run(X, self._no_terms)
        fmin = float(np.minimum.reduce(f, initial=math.inf))  # NaN if any cost is NaN
        if fmin != fmin:
            nan = np.isnan(f)
            n = int(nan.sum())
            warnings.warn(NonFiniteCostWarning(f"{n} cost value(s) were NaN (non-finite input?); set to +inf", n),
                          stacklevel=stacklevel)
            f[nan] = np.inf
            fmin = float(np.minimum.reduce(f, initial=math.inf))
        return f, fmin

    __call__ = evaluate

    def cost(self, x: np.ndarray) -> float:
        """Total cost of one decision vector."""
        return float(self.evaluate(x)[0])

    def breakdown(self, X: np.ndarray) -> np.ndarray:
        """The four **unweighted** terms ``[F1, F2, F3, F4]`` of each row -> ``[pop, 4]``.

        The total is ``breakdown(X) @ options.weights``. Rows with a NaN or an infinity get
        NaN terms (no warning; :meth:`evaluate` is the one that maps them to ``+inf``).
        Extended-mode penalties (terrain clearance) are part of F2.

        Raises:
            ValueError: ``X`` is not ``(pop, dim)`` (or ``(dim,)``).
        """
        X = self._as_batch(X)
        terms = np.empty((X.shape[0], 4))
        self._run(X, terms)
        return terms

    def decode(self, x: np.ndarray) -> np.ndarray:
        """The full path ``[start, w1..wn, goal]`` as ``(n + 2, 3)`` with **absolute** altitudes.

        A batch ``(pop, dim)`` gives ``(pop, n + 2, 3)``. Columns are x, y (cells) and
        ``z_rel + H`` at the MATLAB-rounded cell.

        Raises:
            ValueError: ``x`` is not ``(dim,)`` or ``(pop, dim)``.
        """
        X = self._as_batch(x)
        out = np.empty((X.shape[0], self.n_waypoints + 2, 3))
        K.decode_batch(X, self._H, self._start, self._goal, self.params, out)
        return out[0] if np.asarray(x).ndim == 1 else out

    def collisions(self, X: np.ndarray) -> np.ndarray:
        """Number of collisions of each row of ``X[pop, dim]`` -> int64 ``[pop]``.

        A collision is a (segment, threat) pair whose distance in the xy plane is below
        ``R + D`` (in finite-height mode only where the segment's lower end point is below
        the threat's top) and, with terrain clearance on, a segment with a sample below the
        terrain + margin: exactly the events that F2 charges ``J_pen`` for. A row with a NaN
        or an infinity gets ``-1``. Always computed on the CPU (one thread).

        Raises:
            ValueError: ``X`` is not ``(pop, dim)`` (or ``(dim,)``).
        """
        X = self._as_batch(X)
        out = np.empty(X.shape[0], dtype=np.int64)
        K.collisions_batch(X, self._H, self._start, self._goal, self._threats, self._heights, self.params, out)
        return out

    def feasible(self, X: np.ndarray) -> np.ndarray:
        """``collisions(X) == 0`` per row: the path crosses no threat (and, in extended mode,
        keeps its terrain clearance). The fact, whatever the cost's other terms add up to."""
        return self.collisions(X) == 0

    def verdict(self, x: np.ndarray) -> bool:
        """The point ``x[dim]`` is feasible: no collision counted (:meth:`feasible` of one row).
        What an optimizer's result reports as ``feasible`` (:class:`uavcore.optim.problems.SupportsVerdict`).

        Raises:
            ValueError: ``x`` is not ``(dim,)`` (or ``(1, dim)``).
        """
        X = self._as_batch(x)
        if X.shape[0] != 1:
            msg = f"verdict takes one point, got {X.shape[0]}"
            raise ValueError(msg)
        return bool(self.feasible(X)[0])

    def is_feasible(self, f: float | np.ndarray) -> bool | np.ndarray:
        """The old cost threshold ``f < J_pen`` (kept for comparisons; use :meth:`feasible`).

        It is wrong whenever the collision-free terms alone reach ``J_pen`` (e.g. a long path:
        ``5 F1 >= 1e4`` from about 2000 cells on) - :meth:`feasible` counts the collisions.
        """
        return np.asarray(f) < self.j_pen

    def random(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` uniform samples of the box."""
        return rng.uniform(self.lower, self.upper, (n, self.dim))

    def __repr__(self) -> str:
        return f"Problem({self.instance.id!r}, n_waypoints={self.n_waypoints}, dim={self.dim})"
