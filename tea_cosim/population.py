"""The simulated leaf population: one set of plant parameters per leaf, drawn with a seed.

The paper's leaves are not public, so the population is an assumption of this study. A leaf is drawn in two
stages. First its *maturity* ``m`` in [0, 1] (a Beta distribution); then the branch stiffness
``k = k_min (k_max / k_min)^m``, scattered log-normally, and every other property interpolated between a
young and a mature value by ``m``, each with its own log-normal scatter. So stiffer branches carry tougher,
stronger petioles and larger leaves that the fingers hold more firmly, as maturity makes them
(the paper: "in a situation where the leaf is mature and the petiole is thick, the leaf is difficult to pick").

Every number is a named field of :class:`LeafPopulation`; change it there, not in the code that uses it.
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from ._validation import as_generator
from .errors import InputError

__all__ = ["LeafPopulation", "Leaf", "static_stiffness"]


@dataclass(frozen=True)
class Leaf:
    """One leaf: its maturity and the plant parameters it gives.

    Attributes
    ----------
    maturity : float
        In [0, 1]: 0 a young leaf on a soft shoot, 1 a mature leaf on a stiff branch.
    parameters : dict of str to float
        Plant parameters by their Modelica names (see :data:`tea_cosim.plant.LEAF_PARAMETERS`).
    """

    maturity: float
    parameters: dict

    @property
    def stiffness(self):
        """The branch stiffness k (N/m)."""
        return self.parameters["branchStiffness"]


def static_stiffness(parameters, defaults=None):
    """The stiffness the hand feels when lifting: the branch in series with the petiole's axial stiffness (N/m).

    Parameters
    ----------
    parameters : dict
        Plant parameters (missing ones are taken from ``defaults``).
    defaults : dict, optional
        The plant's default parameters.
    """
    p = dict(defaults or {})
    p.update(parameters)
    k, ka = p["branchStiffness"], p.get("petioleAxialStiffness", 3e4)
    if k <= 0 or ka <= 0:
        raise InputError(f"Parameter `branchStiffness`: must be > 0, got {k}")
    return 1.0 / (1.0 / k + 1.0 / ka)


# (young, mature, log-normal scatter) of each property: plausible magnitudes, not measurements
_PROPERTY_RANGES = {
    "petioleTensileStrength": (3.0, 9.0, 0.12),      # N: "a few newtons" to break a petiole by pulling
    "petioleBendingStrength": (0.8e-3, 2.2e-3, 0.12),  # N m at the base: breaks near 1 to 1.6 rad of bending
    "petioleBendingStiffness": (2.0e-5, 3.5e-5, 0.10),  # N m^2: E about 0.1 GPa, d 1.4 to 1.7 mm
    "petioleFractureTime": (0.15, 0.6, 0.15),       # s: tougher petioles need the load for longer
    "gripFriction": (0.45, 0.75, 0.08),             # larger, thicker blades under the finger pads
    "bladeTearStrength": (0.04, 0.11, 0.12),        # N: kept below 2 M_u / L (a sideways pull tears first)
    "bladeTearEnergy": (0.05, 0.15, 0.15),          # J
    "branchMass": (0.02, 0.05, 0.10),               # kg: effective moving mass of the branch tip
}


@dataclass(frozen=True)
class LeafPopulation:
    """A documented distribution of leaves on their branches.

    Parameters
    ----------
    k_min, k_max : float
        Branch stiffness of the youngest and most mature leaves (N/m); "tens to about a thousand".
    k_scatter : float
        Log-normal scatter of k about its maturity trend (standard deviation of ln k).
    maturity_a, maturity_b : float
        Beta distribution of maturity.
    lateral_ratio_scatter : float
        Scatter of the branch's lateral stiffness about its vertical one (ln ratio).
    petiole_length : tuple of float
        Uniform range of the free petiole length between grip and base (m).
    grip_length : tuple of float
        Uniform range of the length of leaf held between the fingers (m).
    grip_normal_force : float
        The gripper's pinch force (N): a setting of the robot, the same for every leaf.
    ranges : dict
        ``name -> (young, mature, scatter)`` of the other properties.
    """

    k_min: float = 30.0
    k_max: float = 1000.0
    k_scatter: float = 0.15
    maturity_a: float = 1.2
    maturity_b: float = 1.2
    lateral_ratio_scatter: float = 0.2
    petiole_length: tuple = (0.02, 0.03)
    grip_length: tuple = (0.010, 0.014)
    grip_normal_force: float = 10.0
    ranges: dict = field(default_factory=lambda: dict(_PROPERTY_RANGES))

    def __post_init__(self):
        if not (np.isfinite(self.k_min) and np.isfinite(self.k_max)) or self.k_min <= 0 or self.k_max <= self.k_min:
            raise InputError(f"Parameter `k_min`: need 0 < k_min < k_max, got k_min={self.k_min}, k_max={self.k_max}")
        for name in ("k_scatter", "lateral_ratio_scatter"):
            if getattr(self, name) < 0:
                raise InputError(f"Parameter `{name}`: must be >= 0, got {getattr(self, name)}")
        if self.grip_normal_force <= 0:
            raise InputError(f"Parameter `grip_normal_force`: must be > 0, got {self.grip_normal_force}")

    def draw(self, n, random_state=None, maturity=None):
        """Draw ``n`` leaves.

        Parameters
        ----------
        n : int
            Number of leaves (>= 1).
        random_state : numpy.random.Generator or int, optional
        maturity : array_like, shape (n,), optional
            Fix the maturities instead of drawing them (each in [0, 1]).

        Returns
        -------
        list of Leaf

        Examples
        --------
        >>> leaves = LeafPopulation().draw(3, random_state=0)
        >>> [round(leaf.stiffness) for leaf in leaves]  # doctest: +SKIP
        """
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"Parameter `n`: expected a whole number >= 1, got {n!r}")
        rng = as_generator(random_state)
        if maturity is not None:
            m = np.asarray(maturity, dtype=float)
            if m.shape != (n,) or not np.all((m >= 0) & (m <= 1)):
                raise InputError(f"Parameter `maturity`: expected {n} values in [0, 1], got {maturity!r}")
        # each leaf draws all its numbers in a fixed order, so the first leaves do not depend on n
        leaves = []
        for i in range(n):
            mi = rng.beta(self.maturity_a, self.maturity_b) if maturity is None else m[i]
            z = rng.standard_normal(len(self.ranges) + 2)
            u = rng.random(2)
            k = self.k_min * (self.k_max / self.k_min) ** mi * np.exp(self.k_scatter * z[0])
            params = {
                "branchStiffness": float(k),
                "branchLateralStiffness": float(k * np.exp(self.lateral_ratio_scatter * z[1])),
                "petioleLength": float(self.petiole_length[0] + u[0] * (self.petiole_length[1] - self.petiole_length[0])),
                "gripLength": float(self.grip_length[0] + u[1] * (self.grip_length[1] - self.grip_length[0])),
                "gripNormalForce": float(self.grip_normal_force),
            }
            for j, (name, (young, mature, scatter)) in enumerate(self.ranges.items()):
                params[name] = float((young + mi * (mature - young)) * np.exp(scatter * z[2 + j]))
            leaves.append(Leaf(maturity=float(mi), parameters=params))
        return leaves

    def draw_in_range(self, n, k_low, k_high, random_state=None, max_tries=100000):
        """Draw ``n`` leaves whose branch stiffness lies in ``[k_low, k_high]`` (rejection sampling).

        Parameters
        ----------
        n : int
            Number of leaves wanted.
        k_low, k_high : float
            Bounds of the branch stiffness (N/m), ``0 < k_low < k_high``, both included.
        random_state : numpy.random.Generator or int, optional
            Source of the draws.
        max_tries : int
            Most leaves drawn (one at a time with :meth:`draw`) before giving up.

        Returns
        -------
        list of Leaf

        Raises
        ------
        InputError
            If the bounds are invalid, or fewer than ``n`` leaves fell in the range within ``max_tries``
            draws.
        """
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"Parameter `n`: expected a whole number >= 1, got {n!r}")
        if not (0 < k_low < k_high):
            raise InputError(f"Parameter `k_low`: need 0 < k_low < k_high, got {k_low}, {k_high}")
        rng = as_generator(random_state)
        out = []
        for _ in range(max_tries):
            leaf = self.draw(1, rng)[0]
            if k_low <= leaf.stiffness <= k_high:
                out.append(leaf)
                if len(out) == n:
                    return out
        raise InputError(f"Parameter `k_low`: the population rarely reaches [{k_low}, {k_high}] N/m")

    def stratum_edges(self, n, k_low, k_high, n_reference=20000):
        """Edges of ``n`` equally likely strata of the population's branch stiffness within ``[k_low, k_high]``.

        The quantiles of k among the leaves of a reference draw that fall in the band, so that a leaf drawn from
        stratum ``i`` is as likely as one from any other: an operator who spreads ``n`` demonstrations over a
        band this way keeps the band's distribution of k (in expectation) and leaves no gaps by chance. The
        reference draw has its own fixed seed, so the edges depend only on the population's parameters.

        Parameters
        ----------
        n : int
            Number of strata, >= 1.
        k_low, k_high : float
            The band (N/m), ``0 < k_low < k_high``.
        n_reference : int
            Leaves of the reference draw.

        Returns
        -------
        numpy.ndarray, shape (n + 1,)
            Increasing edges from ``k_low`` to ``k_high`` (N/m).

        Raises
        ------
        InputError
            If the bounds are invalid, or fewer than ``n`` reference leaves fall in the band.

        Examples
        --------
        >>> edges = LeafPopulation().stratum_edges(3, 30.0, 110.0)
        >>> edges.shape, float(edges[0]), float(edges[-1])
        ((4,), 30.0, 110.0)
        """
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"Parameter `n`: expected a whole number >= 1, got {n!r}")
        if not (0 < k_low < k_high):
            raise InputError(f"Parameter `k_low`: need 0 < k_low < k_high, got {k_low}, {k_high}")
        k = _reference_stiffness(self, int(n_reference))
        inside = k[(k >= k_low) & (k <= k_high)]
        if inside.size < n:
            raise InputError(f"Parameter `k_low`: the population rarely reaches [{k_low}, {k_high}] N/m "
                             f"({inside.size} of {n_reference} reference leaves)")
        edges = np.quantile(inside, np.linspace(0.0, 1.0, int(n) + 1))
        edges[0], edges[-1] = k_low, k_high
        return edges

    def to_dict(self):
        """The population's settings (for the record of a run)."""
        return asdict(self)


_REFERENCE_CACHE = {}


def _reference_stiffness(population, n):
    """Branch stiffness of a fixed reference draw of ``n`` leaves (cached per population)."""
    key = (repr(sorted(asdict(population).items())), n)
    if key not in _REFERENCE_CACHE:
        # a fixed seed of its own: strata must not depend on (or consume) the caller's random stream
        leaves = population.draw(n, np.random.default_rng(np.random.SeedSequence([20261214, n])))
        if len(_REFERENCE_CACHE) > 64:
            _REFERENCE_CACHE.clear()
        _REFERENCE_CACHE[key] = np.array([leaf.stiffness for leaf in leaves])
    return _REFERENCE_CACHE[key]
