"""The metrics each task writes, declared once.

A task's metrics are a flat dict (``metrics.json``, a row of the results table); what a
task may write is declared here by a :class:`MetricSpec`, and what every run adds by
:data:`RUN_KEYS`. Tracking (recordings, figures, the report, the tables) reads these keys
and nothing else: a test runs every task and fails if any artefact reads a key that no
task declares or that the run did not write (``tests/test_tasks.py``).

A run that cannot compute some of its task's ``always`` keys from what its source provides
(the closed loop of the control task on a recorded flow) leaves them out and says so in two
keys: :data:`NOT_EVALUATED`, the keys left out (space-separated), and :data:`NOT_EVALUATED_WHY`,
one line naming what is missing. Only the keys a spec declares ``waivable`` may be left out.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

#: written by the entry for every run, whatever its task (:mod:`dynobs.run`)
RUN_KEYS = frozenset({"status", "error", "seconds_total", "host", "pid", "pid_start", "dynobs_version",
                      "git_commit", "git_dirty"})
#: the ``always`` keys a run left out, space-separated (only ``waivable`` ones), and why, in one line
NOT_EVALUATED, NOT_EVALUATED_WHY = "not_evaluated", "not_evaluated_why"


@dataclass(frozen=True)
class MetricSpec:
    """The metric keys of one task.

    Attributes
    ----------
    always : frozenset of str
        Written by every run of the task that ends ``ok`` or ``diverged``.
    optional : frozenset of str
        Written by some runs only (by the source's capabilities, the method or the config).
    patterns : tuple of str
        Regular expressions for families of keys (e.g. one per estimator of a comparison).
    waivable : frozenset of str
        Keys of ``always`` that a run may leave out, listing them under :data:`NOT_EVALUATED`
        (what its source cannot provide).
    """

    always: frozenset = field(default_factory=frozenset)
    optional: frozenset = field(default_factory=frozenset)
    patterns: tuple = ()
    waivable: frozenset = field(default_factory=frozenset)

    def declares(self, key: str) -> bool:
        """Whether ``key`` is a metric this task may write."""
        return (key in self.always or key in self.optional or key in RUN_KEYS
                or key in ((NOT_EVALUATED, NOT_EVALUATED_WHY) if self.waivable else ())
                or any(re.fullmatch(p, key) for p in self.patterns))

    def required(self, metrics: Mapping[str, object]) -> frozenset:
        """The ``always`` keys that ``metrics`` must hold: all but those it lists under :data:`NOT_EVALUATED`.

        Raises ``ValueError`` if it lists a key that is not ``waivable``, or lists keys without saying why.
        """
        left_out = frozenset(str(metrics.get(NOT_EVALUATED) or "").split())
        bad = sorted(left_out - self.waivable)
        if bad:
            raise ValueError(f"metrics list {bad} under {NOT_EVALUATED!r}; only {sorted(self.waivable)} may be left out")
        if left_out and not metrics.get(NOT_EVALUATED_WHY):
            raise ValueError(f"metrics leave out {sorted(left_out)} without saying why ({NOT_EVALUATED_WHY!r})")
        return self.always - left_out

    def undeclared(self, keys: Iterable[str]) -> list[str]:
        """The keys of ``keys`` this spec does not declare, sorted."""
        return sorted(k for k in keys if not self.declares(k))


def spec(always: Iterable[str], optional: Iterable[str] = (), patterns: Iterable[str] = (),
         waivable: Iterable[str] = ()) -> MetricSpec:
    """A :class:`MetricSpec` from iterables."""
    return MetricSpec(frozenset(always), frozenset(optional), tuple(patterns), frozenset(waivable))


#: written by the identification (:func:`dynobs.ident.identify`), under ``model.info``, by method and criterion
IDENT_INFO = ("fpe_relative", "hq_relative", "bic_relative", "max_rho_w", "n_flow_poles_mirrored",
              "n_output_sv_floored", "rho_A_w_uncorrected", "ridge_chosen", "noise_colour", "noise_explained",
              "noise_modelled", "cv_relative",
              "sensor_noise_estimated")
#: the hyperparameters of a kernel prior (``ident.regularization``), ``prior_<name>``
IDENT_PATTERNS = (r"prior_\w+",)

OBSERVER = spec(
    always=("fit_energy", "fit_mse", "fit_y1", "fit_y10", "fit_cp", "t_trans", "pod_energy_10", "rho_A_s", "rho_A_w",
            "rho_A_identified", "n_poles_stabilized", "ident_method", "past_horizon", "future_horizon",
            "horizon_criterion", "sensor_rel_err_lstsq", "sensor_err_drop_modes", "t_conv_distance",
            "first_mode_at_sensor", "seconds_data", "seconds_pod", "seconds_ident", "seconds_validation",
            "seconds_oracle"),
    optional=(*IDENT_INFO, "sensor_rel_err_exact", "fit_energy_oracle", "fit_energy_oracle_full", "fit_mse_oracle",
              "oracle_innovation_variance", "sensor_variance", "sensor_noise_G", "oracle_error", "oracle",
              "pod_peak_rss_mb", "pod_start_rss_mb", "pod_method", "pod_backend", "pod_seconds_basis"),
    patterns=(*IDENT_PATTERNS, r"pod_rand_\w+"),
)

STABILITY = spec(
    always=("re_crit", "alpha_crit", "omega_crit_local", "omega_lo_inlet", "omega_hi_inlet", "omega_lo_outlet",
            "omega_hi_outlet", "group_velocity", "group_velocity_band_mean", "omega_max_growth_middle",
            "seconds_stability"),
    patterns=(r"paper_\w+", r"rel_diff_\w+"),
)

VERIFY = spec(  # the checks of dynobs.stability.verify.metrics, some switched off by verify.skip
    always=("unknowns",),
    optional=("ts_nfactor_rel_err", "ts_wavenumber_rel_err", "packet_group_velocity", "reflection_ratio",
              "fringe_footprint_950", "grid_rel_change", "max_growth_rate"),
    patterns=(r"ts_(?:n_lns|n_os|alpha_lns|alpha_os)_[0-9.e+-]+", r"grid_\w+", r"reflection_ratio_\w+",
              r"fringe_footprint_950_\w+", r"seconds_\w+"),
)

_REDUCTIONS = ("energy_reduction", "cp_rms_reduction", "u_rms")
#: what the closed loop gives, which needs the flow's response to the actuator (capability ``actuator``)
CONTROL_LOOP = (*_REDUCTIONS, "energy_reduction_pod", "rho_closed_loop", "reduction", "seconds_closed_loop")
#: the validation of (6.1) on a testing record: unforced (u = 0) and forced by u
CONTROL_FITS = ("fit_energy", "fit_energy_both", "excitation_energy_ratio")
CONTROL = spec(
    always=("rho_A_s", "rho_A_w", "rho_A_identified", "n_poles_stabilized", "past_horizon", "pod_energy_10",
            "fit_energy", "fit_energy_both", "excitation_energy_ratio", "dare_residual", *_REDUCTIONS,
            "energy_reduction_pod", "rho_design", "rho_feedforward", "rho_closed_loop", "objective", "weight",
            "design", "reduction", "seconds_data", "seconds_pod", "seconds_ident", "seconds_validation", "seconds_lqr",
            "seconds_closed_loop"),
    optional=(*(f"ref_{k}" for k in (*_REDUCTIONS, "rho_closed_loop", "reduction")),
              "gap_energy_reduction", "gap_cp_rms_reduction", "paper_energy_reduction", "paper_cp_rms_reduction",
              "seconds_reference", *IDENT_INFO),
    patterns=IDENT_PATTERNS,
    waivable=(*CONTROL_LOOP, *CONTROL_FITS),  # on a recorded flow: the design only (dynobs.tasks.control_record)
)

#: the columns of the comparison table, each also written per estimator as ``<column>_<estimator>``
COMPARE_COLUMNS = ("fit_energy", "fit_y1", "fit_y10", "fit_y20", "fit_cp", "t_trans", "n_parameters", "n_sensors",
                   "q", "rho_A_s", "rho_A_w", "growth_rate", "galerkin_k", "n_impulse_snapshots", "stability",
                   "seconds_fit", "seconds_run")
#: the columns of the comparison table an observer adds: the mean-square FIT of every estimator, and each
#: observer's Wiener oracle from its sensors (dynobs.tasks.compare.observer_oracle) or why it has none
COMPARE_ORACLE_COLUMNS = ("fit_mse", "fit_energy_oracle", "fit_mse_oracle", "oracle_error")
COMPARE = spec(
    always=("pod_energy_10", "primary", "seconds_data", "seconds_pod", "seconds_q_study"),
    optional=("fit_energy", "fit_y1", "fit_y10", "fit_y20", "fit_cp", "t_trans", "n_parameters", "n_sensors", "q",
              "rho_A_s", "rho_A_w", "growth_rate", "galerkin_k", "n_impulse_snapshots", "stability",
              "seconds_galerkin_study", *COMPARE_ORACLE_COLUMNS),
    patterns=(rf"(?:{'|'.join(COMPARE_COLUMNS + COMPARE_ORACLE_COLUMNS)})_\w+", r"field_error_[0-9.e+-]+(?:_\w+)?",
              r"field_error_projection_[0-9.e+-]+", r"seconds_estimator_\w+", r"seconds_oracle_\w+"),
)

#: task name -> its metrics
SPECS: dict[str, MetricSpec] = {"observer": OBSERVER, "stability": STABILITY, "verify_solver": VERIFY,
                                "control": CONTROL, "compare": COMPARE}
