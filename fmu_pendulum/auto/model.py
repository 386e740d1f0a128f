"""Fidelity "auto": the cheapest model accurate enough for the scene, handed over during the run.

Cost per simulated second, measured (benchmarks/results/fmu_cost.csv): the
reduced model is the cheapest model with gravity on (it is cheaper than the rigid ODE's DOP853
step and reproduces the full FEM's θ to far below 1e-4 rad wherever it is valid), the full FEM
is 10²–10³ times dearer. So:

* at initialization: rigid if gravity is off, a torque bound `Mz_max` is given and the body's
  elastic rotation at that torque (first mode's quasi-static tip deflection over the arm) is
  below theta_tol/10 (the rigid ODE is then accurate and, without gravity, a closed form);
  otherwise reduced if its model accepts the body (the static-deflection check at its build) and
  the body at rest uses at most HANDOVER of its validated range, else full; a body whose linear
  static sag exceeds ABSURD_SAG of its length (E = 1e3 Pa: 95 times its length) is refused with
  the reason;
* during the run, reduced → full before a step that would use more than HANDOVER of the reduced
  model's validated range (`ReducedPendulum.validity_margin` at the step's peak spin rate — ω
  and the rigid α over the step — and torque: the deformation it linearizes and its spin
  limit, the range where its measured θ error stays below 1e-4 rad per simulated second), or
  when a reduced step fails; the reduced field (rotation, modal shapes and their second-order
  shortening) is mapped with its angular momentum (`handover.reduced_fields`);
* full → reduced once the steps have stayed within HAND_BACK of that range for CALM_TIME, the
  reduced model's expected error from there stays within HAND_BACK of theta_tol (a hand-back
  the next step would undo), and the field projected on the modal basis
  (`handover.reduced_state`) keeps the elastic energy to HAND_BACK_ENERGY (a body still
  ringing outside the basis stays full).

Every hand-over is recorded in `events` as (time [s], from, to, reason) — the FMU logs them at
Info level. The state is (active model, its state, the time since when the motion is calm), so
get/set/serialize state replay bit for bit across hand-overs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Callable

from ..accuracy import Accuracy
from ..errors import StepFailure
from ..full.accuracy import choose_mesh
from ..params import PendulumParams
from ..reduced.validity import TooSoftForReduced, error_rate
from ..stepping import check_initial, check_inputs, check_positive, peak_rate
from .handover import reduced_fields, reduced_state

HANDOVER = 0.8      # reduced → full above this share of the reduced model's validated range
HAND_BACK = 0.5     # full → reduced below this share ...
CALM_TIME = 0.2     # ... held for this long [s]
HAND_BACK_ENERGY = 0.25  # ... if the projected state's energy is off by less than this share
                         # of the elastic energy
ABSURD_SAG = 0.5    # refuse a body whose linear static sag exceeds this share of its length
MEMBERS = ("rigid", "reduced", "full")  # the fidelities auto chooses among
_DELEGATED = frozenset(("alpha", "energy", "angular_momentum",
                        "max_von_mises", "tip_deflection", "root_strain"))


@dataclass
class AutoState:
    """The state of fidelity auto: the active model's name and state, and since when [s] the full
    model's motion allows handing back (inf: not calm)."""
    active: str           # "rigid" | "reduced" | "full"
    sub: object           # the active model's state
    calm_since: float     # time since when the full model's motion allows handing back [s]
    offset: float = 0.0   # the error estimate of the models active before this one [rad]


class AutoPendulum:
    """The fidelity protocol (`fidelity`) over rigid, reduced and full models of one body.

    Parameters
    ----------
    params : PendulumParams
        The body.
    theta0, omega0 : float
        Initial rigid angle [rad] and rate [rad/s].
    options : SolverOptions or None
        The full model's settings.
    accuracy : fmu_pendulum.accuracy.Accuracy, optional
        theta_tol [rad] and horizon [s]: the error estimates of the models the run goes through
        add up (`error_estimate`), each model keeps what is left, and the reduced model is left
        before its estimate would use more than HANDOVER of theta_tol over the horizon.
    Mz_max : float
        A bound of |Mz| over the run [N m] (0: unknown).
    factory : callable
        ``factory(name, params, theta0, omega0, options)`` builds the member model `name`
        (one of MEMBERS); `fidelity.make_model` passes itself.
    """

    def __init__(self, params: PendulumParams, theta0: float = 0.0, omega0: float = 0.0,
                 options=None, accuracy: Accuracy | None = None, Mz_max: float = 0.0, *,
                 factory: Callable):
        self._factory = factory
        self.p = params.validate()
        self.theta0, self.omega0 = check_initial(theta0, omega0)
        self.accuracy = accuracy or Accuracy()
        self._offset = 0.0
        # the members share the mesh whose space error theta_tol allows (a hand-over maps fields)
        self.p, self.mesh, _, _ = choose_mesh(self.p, self.accuracy)
        self.Mz_max = float(Mz_max)
        if not (math.isfinite(self.Mz_max) and self.Mz_max >= 0):
            raise ValueError(f"Mz_max must be finite and >= 0 (0: no bound), got {Mz_max!r}")
        self.options = options
        self.models = {}
        self.events: list[tuple[float, str, str, str]] = []
        try:
            red = self._model("reduced")
            used = 1.0 - red.validity_margin(self.omega0, 0.0)
            self.initial, why = ("reduced", "the reduced model accepts the body") \
                if used <= HANDOVER else ("full", f"the body at rest uses {used:.2g} of the "
                                          f"reduced model's validated range")
        except TooSoftForReduced as e:
            if e.ratio > ABSURD_SAG:
                raise ValueError(f"fidelity auto refuses the body: its linear static deflection "
                                 f"is {e.ratio:.3g} times its length (more than {ABSURD_SAG:g}), "
                                 f"where no model of this FMU applies ({e})") from None
            self.initial, why = "full", f"the reduced model refuses the body ({e})"
        if self.initial == "reduced" and self._rigid_suffices():
            self.initial, why = "rigid", (f"gravity off and the elastic rotation at Mz_max = "
                                          f"{self.Mz_max:g} N m is below theta_tol/10")
        self.events.append((0.0, "", self.initial, why))
        self.reset()

    # ------------------------------------------------------------------ models
    def _model(self, name: str):
        if name not in self.models:
            extra = {}
            if name == "rigid":  # the elastic rotation the rigid model charges: the first mode's
                extra["elastic_rotation"] = abs(self.models["reduced"].modal.tip_compliance) \
                    / self.p.l_center
            self.models[name] = self._factory(name, self.p, self.theta0, self.omega0,
                                              self.options, accuracy=self.accuracy,
                                              mesh=self.mesh, **extra)
        return self.models[name]

    @property
    def theta_tol(self) -> float:
        """What the run asks of θ [rad] (`accuracy`)."""
        return self.accuracy.theta_tol

    def _budget(self):
        """The active model keeps what the models before it left of theta_tol."""
        self.model.accuracy = Accuracy(max(self.theta_tol - self._offset, 1e-300),
                                       self.accuracy.horizon)

    @property
    def error_estimate(self) -> float:
        """|θ − converged θ| so far, estimated [rad]: the models' estimates added up."""
        return self._offset + self.model.error_estimate

    def _rigid_suffices(self) -> bool:
        if self.p.gravity or self.Mz_max <= 0:
            return False
        kappa = abs(self.models["reduced"].modal.tip_compliance)
        return kappa * self.Mz_max / self.p.l_center < 0.1 * self.theta_tol

    @property
    def active(self) -> str:
        """Name of the model that computes the current step."""
        return self._active

    @property
    def model(self):
        """The model that computes the current step."""
        return self._model(self._active)

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial model at (θ0, ω0), t = 0."""
        self._model(self.initial).reset()
        self._active, self._calm_since, self._offset = self.initial, math.inf, 0.0
        self._budget()

    def get_state(self) -> AutoState:
        """A copy of the state (`AutoState`): restoring it replays bit for bit, across hand-overs."""
        return AutoState(self._active, self.model.get_state(), self._calm_since, self._offset)

    def set_state(self, state: AutoState):
        """Restore a state of `get_state` (ValueError for an unknown active model)."""
        if state.active not in MEMBERS:
            raise ValueError(f"unknown active model {state.active!r}")
        self._model(state.active).set_state(state.sub)
        self._active, self._calm_since = state.active, float(state.calm_since)
        self._offset = float(state.offset)
        self._budget()

    # ------------------------------------------------------------------ outputs
    @property
    def rigid(self):
        """The rigid properties of the active model's mesh (`rigid.RigidProperties`)."""
        return self.model.rigid

    @property
    def modal(self):
        """The body's modal data (of the reduced model's basis when there is one)."""
        return self.models["reduced"].modal if "reduced" in self.models else self.model.modal

    @property
    def stats(self) -> dict:
        """Work counters of each member model built so far, by name."""
        return {name: dict(m.stats) for name, m in self.models.items() if hasattr(m, "stats")}

    @property
    def t(self) -> float:
        """Time [s] (the active model's)."""
        return self.models[self._active].t

    @property
    def theta(self) -> float:
        """Rotation angle [rad] (the active model's)."""
        return self.models[self._active].theta

    @property
    def omega(self) -> float:
        """Angular velocity [rad/s] (the active model's)."""
        return self.models[self._active].omega

    def __getattr__(self, name):
        # alpha and the output methods are the active model's (t, theta, omega: the properties)
        if name in _DELEGATED:
            return getattr(self.model, name)
        raise AttributeError(name)

    # ------------------------------------------------------------------ stepping
    def step(self, Mz: float, dt: float):
        """Advance by dt [s] with Mz [N m] held, as one communication step (`advance`)."""
        self.advance(Mz, dt, dt)

    def advance(self, Mz: float, H: float, dt_max: float):
        """Advance by H [s] with the model the motion needs (module docstring); atomic."""
        Mz, H = check_inputs(Mz, H)
        dt_max = check_positive("dt_max", dt_max)
        active, calm, offset = self._active, self._calm_since, self._offset
        n_events = len(self.events)
        # the reduced model rolls back without copies (`ReducedPendulum.checkpoint`); a step that
        # starts on another model, through its state copy
        start = self.models["reduced"].checkpoint() if active == "reduced" else self.get_state()
        try:
            self._advance(Mz, H, dt_max)
        except BaseException:
            if active == "reduced":
                self.models["reduced"].restore(start)
                self._active, self._calm_since, self._offset = active, calm, offset
            else:
                self.set_state(start)
            del self.events[n_events:]
            raise

    def _advance(self, Mz, H, dt_max):
        if self._active == "reduced":
            self._advance_reduced(Mz, H, dt_max)
        if self._active == "full":
            self.models["full"].advance(Mz, H, dt_max)
            self._maybe_hand_back(Mz, H)
        elif self._active == "rigid":
            self.models["rigid"].advance(Mz, H, dt_max)

    def _advance_reduced(self, Mz, H, dt_max):
        """The reduced model's step, or the hand-over to full before or after it (module
        docstring)."""
        red = self.models["reduced"]
        rate = peak_rate(red.omega, red.rigid_alpha(Mz), H)
        margin, eps = red.margin_and_ratio(rate, Mz)
        used = 1.0 - margin
        expected = self._expected(red.error_estimate, red.t, eps)
        if used > HANDOVER:
            self._to_full(f"the step (peak spin rate {rate:.4g} rad/s, Mz {Mz:.4g} N m) "
                          f"would use {used:.2g} of the reduced model's validated range "
                          f"(limit {HANDOVER:g}; spin limit {red.spin_limit:.4g} rad/s)")
        elif expected > HANDOVER * self.theta_tol:
            self._to_full(f"the reduced model's error estimate would reach {expected:.3g} "
                          f"rad over the horizon at this step's deflection (limit "
                          f"{HANDOVER:g} of theta_tol = {self.theta_tol:g} rad)")
        else:
            try:
                red.advance_at(Mz, H, dt_max, rate)
            except StepFailure as e:
                self._to_full(f"reduced step failed ({e.kind}: {e})")

    def _peak_rate(self, Mz: float, H: float) -> float:
        m = self.models[self._active]
        om = m.omega
        alpha = m.rigid_alpha(Mz) if self._active == "reduced" else \
            float(m.rigid.alpha(m.theta, Mz))
        return peak_rate(om, alpha, H)

    def _expected(self, estimate: float, t: float, eps: float) -> float:
        """The run's error estimate at the horizon [rad] if the reduced model ran from time t [s]
        on at the deflection ratio eps [-]: the offset so far, the active model's estimate and
        the reduced model's error rate over the time left."""
        return self._offset + estimate + max(self.accuracy.horizon - t, 0.0) * error_rate(eps)

    def _to_full(self, reason: str):
        red, full = self.models["reduced"], self._model("full")
        rs = red.get_state()
        u, v = reduced_fields(red)
        fs = full.state_from_fields(rs.t, rs.theta, u, v, rs.Mz_last, rs.work, rs.dissipated)
        full.set_state(fs)
        self.events.append((rs.t, "reduced", "full", reason))
        self._offset += red.error_estimate
        self._active, self._calm_since = "full", math.inf
        self._budget()

    def _maybe_hand_back(self, Mz: float, H: float):
        red = self.models.get("reduced")
        if red is None:
            return
        full = self.models["full"]
        rate = self._peak_rate(Mz, H)
        if 1.0 - red.validity_margin(rate, Mz) >= HAND_BACK:
            self._calm_since = math.inf
            return
        self._calm_since = min(self._calm_since, full.t)
        if full.t - self._calm_since < CALM_TIME:
            return
        # a hand-back the next step would undo loses the field outside the basis for nothing:
        # the reduced model's expected error must stay within HAND_BACK of theta_tol too
        if self._expected(full.error_estimate, full.t,
                          red.deflection_ratio(rate, Mz)) > HAND_BACK * self.theta_tol:
            return
        fs = full.get_state()
        rs = reduced_state(red, fs.t, fs.theta, fs.u[: full.nV], fs.v[: full.nV],
                           full.angular_momentum(), fs.Mz_last, fs.work, fs.dissipated)
        red.set_state(rs)
        # the projection must carry the elastic motion: its energy error against the full
        # field's elastic energy (strain + kinetic beyond the rigid rotation's ½ ω L)
        e_full, e_red = full.energy(), red.energy()
        elastic = e_full["strain"] + e_full["kinetic"] - 0.5 * full.omega * full.angular_momentum()
        mismatch = abs(e_red["total"] - e_full["total"])
        if mismatch > HAND_BACK_ENERGY * max(elastic, 1e-12):
            return
        self.events.append((fs.t, "full", "reduced",
                            f"the steps used less than {HAND_BACK:g} of the reduced model's "
                            f"validated range for {CALM_TIME:g} s and the modal basis carries "
                            f"the elastic motion (energy error {mismatch / max(elastic, 1e-12):.2g})"))
        self._offset += full.error_estimate
        self._active, self._calm_since = "reduced", math.inf
        self._budget()
