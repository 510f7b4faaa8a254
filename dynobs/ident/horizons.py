"""What a learning section of ``ident.n_snap`` samples allows: the one home of the horizon rules.

:func:`plan_horizons` checks, from (n_snap, order, number of inputs, ``ident.*``), that the
identification can run, and returns the horizons it will use; the plan
(:func:`dynobs.config.make_plan`) calls it before any simulation, and every method calls it
again on the data it receives, so the two can never disagree. Light: no numerics imported.

``markov`` (:mod:`dynobs.ident.markov`): P lags of each of the n_u inputs.
  * a realization of order n from P block columns of n_u inputs needs P n_u >= n;
  * a given P needs more rows than lags, P < n_snap / (n_u + 1);
  * chosen from the data: searched over [min(ceil(2 n / n_u), P_max), P_max],
    P_max = ``ident.max_past_horizon`` or n_snap // (n_u + 2) (n_snap // 3 for one input:
    P n_u <= M / 2 on the selection rows M = n_snap - P_max, where the criteria are reliable).

``subspace`` (:mod:`dynobs.ident.subspace`): past horizon p and future horizon f.
  * (f - 1) n_y >= n (the extended observability matrix holds the state);
  * the instruments hold the state: p n_u (+ p n_y with past outputs) >= n;
  * more Hankel columns than rows of [U_f; instruments]: n_snap - p - f + 1 > p (n_u (+ n_y)) + f n_u;
  * chosen from the data: the estimated delay, in [ceil(n / n_u), p_max] with p_max of
    :func:`subspace_max_past` (Hankel columns >= 1.1 rows, at most n_snap / 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Horizons:
    """The horizons an identification will use.

    Attributes
    ----------
    method : str
        ``ident.method``.
    past : int or None
        The given past horizon (``ident.past_horizon``), or None: chosen from the data in
        [past_min, past_max].
    past_min, past_max : int
        The range a data-driven choice is confined to (both = ``past`` when given).
    past_longest : int
        ``markov``: the longest P the record holds (n_snap // (n_u + 1) - 1); searched when the
        criterion's choice reaches the default ``past_max`` (a short record), with a warning.
    future : int
        f of the subspace method (0 for ``markov``).
    n_inputs : int
    """

    method: str
    past: int | None
    past_min: int
    past_max: int
    future: int
    n_inputs: int
    past_longest: int = 0


def subspace_max_past(n_snap: int, future: int, n_inputs: int, margin: float = 1.1) -> int:
    """Largest p whose past-input Hankel matrices keep ``margin`` times more columns than
    [U_f; U_p] has rows, N - p - f + 1 >= margin (p + f) n_u, and at most N / 3."""
    p = int((n_snap - future + 1 - margin * future * n_inputs) / (1 + margin * n_inputs))
    return max(0, min(p, n_snap // 3))


def markov_max_past(n_snap: int, n_inputs: int) -> int:
    """Default largest P of the ``markov`` search: n_snap // (n_u + 2) (n_snap // 3 for one input)."""
    return n_snap // (n_inputs + 2)


def plan_horizons(n_snap: int, order: int, n_inputs: int, cfg: Any, n_outputs: int | None = None) -> Horizons:
    """Check that ``cfg`` (an :class:`~dynobs.ident.config.IdentConfig`) can identify an order-``order``
    model from ``n_inputs`` inputs on ``n_snap`` samples, and return its horizons.

    Parameters
    ----------
    n_snap : int
        Samples of the learning section.
    order : int
        Model order n.
    n_inputs : int
        n_u (1: the sensor s; several sensors; (s, u) for the control model (6.1)).
    cfg : IdentConfig
        ``ident.*`` (``method``, ``past_horizon``, ``max_past_horizon``, ``future_horizon``,
        ``instruments``).
    n_outputs : int, optional
        n_y; default ``order`` (the observer in POD coordinates has n_y = n).

    Returns
    -------
    Horizons

    Raises
    ------
    ValueError
        Naming the ``ident.*`` key, the value received and what would work.
    """
    n_u, n, N = int(n_inputs), int(order), int(n_snap)
    n_y = n if n_outputs is None else int(n_outputs)
    if n_u < 1:
        raise ValueError(f"the identification needs at least one input, received {n_u}")
    P_given = cfg.past_horizon
    p_floor = -(-n // n_u)  # ceil(n / n_u): the Hankel matrix must hold the state
    if cfg.method == "markov":
        upper = N // (n_u + 1)  # exclusive: more rows than lags of each input
        if P_given is not None:
            if not p_floor <= P_given < upper:
                raise ValueError(
                    f"ident.past_horizon={P_given} must lie in [ceil(order / n_inputs) = {p_floor}, "
                    f"n_snap/(n_inputs + 1) = {upper}) (order {n}, {n_u} input(s), ident.n_snap={N}); "
                    "set it in that range or null (chosen from the data)")
            return Horizons("markov", int(P_given), int(P_given), int(P_given), 0, n_u)
        P_max = cfg.max_past_horizon or markov_max_past(N, n_u)
        if P_max < p_floor:
            raise ValueError(
                f"ident.n_snap={N} is too short for order {n} from {n_u} input(s): the past horizon is "
                f"searched up to {P_max} (ident.max_past_horizon, default n_snap/(n_inputs + 2)) < "
                f"ceil(order / n_inputs) = {p_floor}; raise ident.n_snap to at least {p_floor * (n_u + 2)} "
                "or lower pod.k")
        return Horizons("markov", None, min(-(-2 * n // n_u), P_max), P_max, 0, n_u, max(P_max, upper - 1))
    f = int(cfg.future_horizon)
    if f < 2 or (f - 1) * n_y < n:
        raise ValueError(
            f"ident.future_horizon={f} too short: need (f-1)*n_outputs >= order ({n_y} outputs, order {n}); "
            f"raise ident.future_horizon to at least {max(2, -(-n // n_y) + 1)}")
    po = cfg.instruments == "past_inputs_outputs"
    rows_per_lag = n_u + (n_y if po else 0)
    if P_given is not None and not po and P_given * n_u < n:
        raise ValueError(
            f"ident.past_horizon={P_given} too short: past-input instruments need p * n_inputs >= order "
            f"({n_u} input(s), order {n}); raise ident.past_horizon to at least {p_floor}")
    p_min = p_floor if P_given is None else int(P_given)  # the shortest past horizon the run can use
    rows = p_min * rows_per_lag + f * n_u
    if N - p_min - f + 1 <= rows:
        raise ValueError(
            f"ident.n_snap={N} samples are too few for ident.future_horizon={f} and a past horizon of "
            f"{p_min} ({n_u} input(s)): need n_snap > {rows + p_min + f - 1}; raise ident.n_snap or "
            "shorten the horizons")
    if P_given is not None:
        return Horizons("subspace", int(P_given), int(P_given), int(P_given), f, n_u)
    return Horizons("subspace", None, p_floor, max(p_floor, subspace_max_past(N, f, n_u)), f, n_u)


def needed_record(delay: int, n_inputs: int = 1) -> int:
    """The n_snap whose default ``markov`` search reaches a past horizon of ``delay`` samples."""
    return int(delay) * (int(n_inputs) + 2)


def short_record_warning(n_snap: int, P: int, horizons: Horizons) -> str | None:
    """The warning of a record too short for the horizon the data ask for, or None.

    Called when the criterion's choice reached the default bound ``past_max`` and was searched
    again up to ``past_longest``: ``P`` is the new choice. The delay from the sensor to the end
    of the snapshot window is at least ``P`` samples if the choice reaches ``past_longest`` again.
    """
    if P < horizons.past_longest:
        return (f"ident.n_snap={n_snap}: the past horizon the data ask for ({P} samples) exceeds the default "
                f"search bound n_snap/(n_inputs + 2) = {horizons.past_max}; it was searched up to "
                f"{horizons.past_longest} (fewer rows per lag, more variance); ident.n_snap >= "
                f"{needed_record(P, horizons.n_inputs)} would hold it with the default bound")
    return (f"ident.n_snap={n_snap} is too short: the past horizon the data ask for reaches the longest the "
            f"record holds ({horizons.past_longest} samples): the delay from the sensor to the end of the "
            f"snapshot window may be longer, and the observer then misses what reaches the window's end; "
            f"ident.n_snap >= {needed_record(P, horizons.n_inputs)} would hold it")
