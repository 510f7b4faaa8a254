"""The statements of §5 (and §3.3) of [1], checked against a comparison's numbers.

The paper's comparison is qualitative; each statement is made testable here by an
explicit criterion, and :func:`check_claims` returns, for every statement whose
estimators were run, our numbers and whether they confirm it. The criteria are ours.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: how far below the observer "well below" is, in FIT points
WELL_BELOW = 10.0
#: "comparable" FITs differ by at most this many points
COMPARABLE = 10.0
#: "recovers almost nothing": a relative field error (energy norm) of at least this
NOTHING = 0.8


def _find(table: Sequence[dict], kind: str, layout: str | None = None, q: int | None = 1) -> dict | None:
    for row in table:
        if row["kind"] == kind and (layout is None or row["layout"] == layout) and (kind != "lse" or row["q"] == q):
            return row
    return None


def _verdict(ok: bool | None) -> str:
    return "not run" if ok is None else ("confirmed" if ok else "refuted")


def _fmt(v: float) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.2f}"


def check_claims(table: Sequence[dict], galerkin_study: Sequence[dict], field_at: Sequence[float],
                 q_study: Sequence[dict] = ()) -> list[dict]:
    """The §5 statements with our numbers; rows ``claim, where, criterion, ours, verdict``.

    Two rows past the paper come from the q study: how many delays the time-delay LSE from
    s needs to match the observer, and whether it reaches the Kalman filter of the true system.
    """
    t = f"{field_at[0]:g}" if field_at else None
    err = f"field_error_{t}"
    obs = _find(table, "observer", "s")
    gk = _find(table, "galerkin_kalman")
    out = []

    def add(claim: str, where: str, criterion: str, ours: str, ok: bool | None) -> None:
        out.append({"claim": claim, "where": where, "criterion": criterion, "ours": ours, "verdict": _verdict(ok)})

    d = _find(table, "lse", "d")
    if obs and d:
        add("LSE from 10 sensors in [500, 950] is well below the observer in FIT_E", "§5.2, Fig. 14",
            f"FIT_E(LSE d) < FIT_E(observer) - {WELL_BELOW:g}",
            f"observer {_fmt(obs['fit_energy'])}, LSE (d) {_fmt(d['fit_energy'])}",
            d["fit_energy"] < obs["fit_energy"] - WELL_BELOW)
    for layout, xs in (("f_caption", "150 and 950 (caption)"), ("f_text", "200 and 950 (text)")):
        f = _find(table, "lse", layout)
        if f and t is not None:
            add(f"LSE from two sensors at x = {xs} recovers almost nothing", "§5.2, Fig. 15(f)",
                f"field error at t = {t} >= {NOTHING:g}",
                f"field error {_fmt(f[err])}, FIT_E {_fmt(f['fit_energy'])}", f[err] >= NOTHING)
    layouts = {lay: _find(table, "lse", lay) for lay in ("c", "d", "e", "f_caption")}
    if t is not None and all(layouts.values()):
        errs = {lay: r[err] for lay, r in layouts.items()}
        add("LSE needs sensors over the whole domain: (c) is the best layout", "§5.2, Fig. 15(c-f)",
            f"field error at t = {t}: (c) smallest of (c)-(f)",
            ", ".join(f"({lay}) {_fmt(e)}" for lay, e in errs.items()), min(errs, key=errs.get) == "c")
    if obs and t is not None:
        many = [r for r in table if r["kind"] == "lse" and r["q"] == 1 and r.get("n_sensors", 1) > 1]
        best = min(many, key=lambda r: r[err], default=None)
        if best is not None:
            add("the observer from one sensor beats LSE from many", "§5.2, Fig. 15",
                f"field error at t = {t}: observer < every static LSE from several sensors",
                f"observer {_fmt(obs[err])}, best LSE ({best['estimator']}) {_fmt(best[err])}", obs[err] < best[err])
    d_all = next((r for r in table if r["kind"] == "lse" and r["layout"] == "d" and r["q"] == 1
                  and r is not d), None)
    if d and d_all:
        add("more than 20 POD modes do not improve LSE", "§5.2",
            f"|FIT_E difference| <= 1 between the LSE (d) runs ({d['estimator']}, {d_all['estimator']})",
            f"{_fmt(d['fit_energy'])} vs {_fmt(d_all['fit_energy'])}",
            abs(d["fit_energy"] - d_all["fit_energy"]) <= 1.0)
    if obs and gk:
        dy1, dy10 = abs(gk["fit_y1"] - obs["fit_y1"]), abs(gk["fit_y10"] - obs["fit_y10"])
        add("the Galerkin observer is comparable to the identified one in y_1 and y_10", "§5.1, Fig. 13",
            f"|FIT difference| <= {COMPARABLE:g} for y_1 and y_10",
            f"y_1: {_fmt(obs['fit_y1'])} vs {_fmt(gk['fit_y1'])}; y_10: {_fmt(obs['fit_y10'])} vs "
            f"{_fmt(gk['fit_y10'])}; FIT_E {_fmt(obs['fit_energy'])} vs {_fmt(gk['fit_energy'])}",
            dy1 <= COMPARABLE and dy10 <= COMPARABLE)
    built = [r for r in galerkin_study if "stability" in r]
    if built:
        bad = [r for r in built if r["stability"] != "stable"]
        n_unstable = sum(r["stability"] == "unstable" for r in built)
        add("Galerkin models from a coarsely sampled impulse response may be unstable", "§3.3",
            "some model of the Galerkin study is not stable (an eigenvalue of A'_w with Re >= 0)",
            f"{n_unstable} unstable and {len(bad) - n_unstable} marginal of {len(built)} models"
            + "".join(f"; {r['stability']}: k = {r['k']}, dt = {r['impulse_dt']:g}, length {r['impulse_length']:g}"
                      for r in bad[:3]), bool(bad))
    curve = sorted((r for r in q_study if r["layout"] == "s" and "fit_energy" in r), key=lambda r: r["q"])
    for ref, name in ((obs, "the identified observer"), (_find(table, "true_kalman"), "the true Kalman filter")):
        if ref and curve:
            hit = next((r for r in curve if r["fit_energy"] >= ref["fit_energy"] - 1.0), None)
            add(f"the time-delay LSE from s reaches {name}", "past the paper",
                f"some q of the study has FIT_E >= FIT_E({ref['estimator']}) - 1",
                (f"from q = {hit['q']} ({hit['n_parameters']} parameters): {_fmt(hit['fit_energy'])}" if hit else
                 f"best {_fmt(max(r['fit_energy'] for r in curve))} at q <= {curve[-1]['q']}")
                + f" vs {_fmt(ref['fit_energy'])}", hit is not None)
    lse_rows = [r for r in table if r["kind"] == "lse" and r["q"] == 1]
    if obs and lse_rows:
        worst = max(r["t_trans"] for r in lse_rows)
        add("the LSE has no transient, the observer one of about T_conv", "§5.2, §4.5",
            "t_trans(static LSE) < t_trans(observer)",
            f"observer {_fmt(obs['t_trans'])}, static LSE at most {_fmt(worst)}", worst < obs["t_trans"])
    return out
