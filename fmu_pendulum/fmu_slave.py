"""FMI 2.0 co-simulation slave (pythonfmu 0.7.0): the FMI face of `fidelity.make_model`.

Deliberately thin: parameters are collected, the model is built once in
exit_initialization_mode (when parameters are final), each doStep is one `model.advance`.

How pythonfmu 0.7.0 maps Python to FMI statuses (read from its export library, the guide's FMU page):
an exception escaping any slave method becomes fmi2Fatal; `do_step` returning False becomes
fmi2Discard; the return values of exit_initialization_mode, _set_fmu_state and the setters are
ignored (always fmi2OK). Therefore nothing here lets an exception escape: user errors are logged
through the FMI logger (status Error/Discard, '%' escaped) and the step is refused.
"""
from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from fmu_pendulum import fidelity, state_codec
from fmu_pendulum.errors import StepFailure
from fmu_pendulum.accuracy import from_experiment
from fmu_pendulum.fmi_variables import (ACCURACY_PROPERTIES, GEOMETRY_MATERIAL, LAZY,
                                        MASS_PROPERTIES, MODAL_PROPERTIES, PARAMETERS, UNITS)
from fmu_pendulum.full.options import SolverOptions
from fmu_pendulum.full.schemes import SCHEMES
from fmu_pendulum.params import PendulumParams
from fmu_pendulum import pythonfmu_fixes

# pythonfmu 0.7.0 re-executes this module per instantiation and then drops a reference to its
# __dict__ it does not own: take it back (pythonfmu_fixes)
pythonfmu_fixes.compensate_reexecution(globals(), locals())

# every fidelity's modules are imported when the FMU is instantiated, not when a model is built:
# a host may delete the extracted copy the package came from in between (fmpy.simulate_fmu
# removes its temporary folder), and a later lazy import from it would fail
fidelity.load_all()

def escape(msg: str) -> str:
    """C hosts pass FMI log messages through printf: a literal '%' must be '%%'."""
    return str(msg).replace("%", "%%")


class FEMPendulum(Fmi2Slave):
    """The FMI 2.0 co-simulation slave: input Mz, outputs θ, ω and the lazy elastic outputs, the
    parameters of PARAMETERS (module docstring)."""
    author = "fem-pendulum-fmu"
    description = ("Deformable 2D steel pendulum (nonlinear FEM, NGSolve) driven by a hinge "
                   "torque Mz; outputs the rigid-proxy angle and angular velocity")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.01)

    def __init__(self, **kwargs):
        # pythonfmu 0.7.0 workarounds: free the slave objects it dropped at reset/free, and
        # release its export library's state before the C exit handlers (pythonfmu_fixes)
        pythonfmu_fixes.collect_dropped(self)
        pythonfmu_fixes.release_at_exit(kwargs.get("resources"))
        super().__init__(**kwargs)
        self.par = {name: spec[1] for name, spec in PARAMETERS.items()}
        # fmi2SetupExperiment's times and tolerance, and the parameters the user set
        self.setup = {"start": 0.0, "stop": None, "tolerance": None, "explicit": []}
        self.Mz = 0.0
        self.time = 0.0
        self.model = None        # built in exit_initialization_mode
        self._dt_max = float(self.par["dt_max"])  # [s], final with the model
        self.init_error = None   # why the model could not be built
        self._version = 0        # bumped on every state change; keys the lazy-output cache
        self._cache = {}
        self._units = {"Mz": "N.m", "theta": "rad", "omega": "rad/s"}
        self._body_cache = (None, None)  # (parameter values, model) for reads before init
        self._register_inputs_and_outputs()
        self._register_parameters()

    def _register_inputs_and_outputs(self):
        """Mz, θ, fidelity_active, ω and the lazy outputs, in this order (their value
        references)."""
        self.register_variable(Real("Mz", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous,
                                    description="drive torque at the hinge, held over the step",
                                    getter=lambda: self.Mz, setter=self._set_Mz))
        self.register_variable(Real("theta", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact,
                                    description="rotation angle (best-fit rigid proxy, unwrapped)",
                                    getter=lambda: self._read("theta")))
        self.register_variable(Integer("fidelity_active", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.calculated,
                                       description="model computing the last step: 0 rigid, 1 "
                                       "reduced, 2 full (fidelity auto hands over between them)",
                                       getter=self._active_code))
        self.register_variable(Real("omega", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact,
                                    description="angular velocity (angular momentum / inertia)",
                                    getter=lambda: self._read("omega")))
        for name, (unit, desc, _) in LAZY.items():
            if unit:
                self._units[name] = unit
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, description=desc,
                                        getter=lambda n=name: self._lazy(n)))

    def _register_parameters(self):
        """The calculated parameters (mass and modal properties), the parameters, then the
        accuracy the run keeps."""
        for name, (unit, desc) in {**MASS_PROPERTIES, **MODAL_PROPERTIES}.items():
            self._units[name] = unit
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.calculated, description=desc,
                                        getter=lambda n=name: self._body_property(n)))
        for name, (kind, _, unit, desc) in PARAMETERS.items():
            if unit:
                self._units[name] = unit
            self.register_variable(kind(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=desc,
                                        getter=lambda n=name: self.par[n],
                                        setter=lambda v, n=name: self._set_parameter(n, v)))
        for name, (unit, desc) in ACCURACY_PROPERTIES.items():
            self._units[name] = unit
            self.register_variable(Real(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.calculated, description=desc,
                                        getter=self._theta_tol_used))

    def _theta_tol_used(self) -> float:
        try:
            return self._accuracy().theta_tol
        except Exception as e:  # a read must never take the FMU down
            self._log(f"could not compute theta_tol_used: {e}", Fmi2Status.warning)
            return math.nan

    # ------------------------------------------------------------------ logging
    def _log(self, msg: str, status: Fmi2Status):
        self.log(escape(msg), status)

    # ------------------------------------------------------------------ variables
    def _set_Mz(self, value):
        self.Mz = float(value)  # checked at doStep, where a non-OK status can be returned

    def _set_parameter(self, name, value):
        if self.model is not None:
            self._log(f"parameter {name} is fixed after initialization; "
                      f"set to {value!r} ignored", Fmi2Status.error)
            return
        self.par[name] = value
        if name not in self.setup["explicit"]:
            self.setup["explicit"] = sorted(self.setup["explicit"] + [name])

    def _accuracy(self, par: dict | None = None, setup: dict | None = None):
        """The run's `accuracy.Accuracy` from the parameters and the experiment
        (`accuracy.from_experiment`; an explicit theta_tol wins)."""
        par, setup = par or self.par, setup or self.setup
        return from_experiment(float(par["theta_tol"]), "theta_tol" in setup["explicit"],
                               setup["tolerance"], setup["start"], setup["stop"])

    def _read(self, name):
        if self.model is None:
            return self.par[name + "0"]  # theta0/omega0: the exact initial values
        return getattr(self.model, name)

    def _active_code(self) -> int:
        if self.model is None:
            return -1
        return fidelity.active_codes()[getattr(self.model, "active", self.par["fidelity"])]

    def _lazy(self, name):
        if self.model is None:
            return math.nan
        key = (self._version, name)
        if key not in self._cache:
            try:
                value = float(LAZY[name][2](self.model))
            except Exception as e:  # an output must never take the FMU down
                self._log(f"could not compute {name}: {e}", Fmi2Status.warning)
                value = math.nan
            self._cache = {k: v for k, v in self._cache.items() if k[0] == self._version}
            self._cache[key] = value
        return self._cache[key]

    def _body_property(self, name):
        """m [kg], I [kg m²], ℓ [m], f1 [Hz] or the tip compliance [m/(N m)] of the body: the
        model's once built; before that (a read in initialization mode) of a model of the
        current parameter values (the modal data of the reduced fidelity's basis)."""
        model = self.model
        if model is None:
            key = tuple(self.par[k] for k in GEOMETRY_MATERIAL) + (self.par["fidelity"],)
            if self._body_cache[0] != key:
                try:
                    params = PendulumParams(**dict(zip(GEOMETRY_MATERIAL, key))).validate()
                    kind = "rigid" if self.par["fidelity"] == "rigid" else "reduced"
                    self._body_cache = (key, fidelity.make_model(kind, params))
                except Exception as e:  # a read must never take the FMU down
                    self._log(f"could not compute {name}: {e}", Fmi2Status.warning)
                    return math.nan
            model = self._body_cache[1]
        try:
            props = model.rigid if name in MASS_PROPERTIES else model.modal
            return float(getattr(props, name))
        except Exception as e:  # a read must never take the FMU down
            self._log(f"could not compute {name}: {e}", Fmi2Status.warning)
            return math.nan

    def _changed(self):
        self._version += 1
        self._cache = {}

    # ------------------------------------------------------------------ lifecycle
    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the start time [s], the stop time (the horizon of theta_tol) and
        the relative tolerance (theta_tol unless the parameter is set; `accuracy`)."""
        self.time = float(start_time)
        self.setup = dict(self.setup, start=float(start_time),
                          stop=None if stop_time is None else float(stop_time),
                          tolerance=None if tolerance is None else float(tolerance))

    def exit_initialization_mode(self):
        """Build the model from the final parameters; a bad value is logged as Error and every later
        step refused."""
        try:
            self.model = self._build(self.par, self.setup)
            self._dt_max = float(self.par["dt_max"])
            self.init_error = None
            self._log_events()
        except Exception as e:
            self.model = None
            self.init_error = f"{type(e).__name__}: {e}" if not isinstance(e, ValueError) else str(e)
            self._log(f"initialization failed, invalid parameters: {self.init_error}",
                      Fmi2Status.error)
        self._changed()

    @staticmethod
    def _build(par: dict, setup: dict):
        """Model for the parameter dict and the experiment's setup; ValueError with a clear
        message for a bad value."""
        dt_max = float(par["dt_max"])
        if not (math.isfinite(dt_max) and dt_max > 0):
            raise ValueError(f"parameter dt_max must be finite and > 0, got {dt_max!r}")
        if par["scheme"] not in SCHEMES:
            raise ValueError(f"parameter scheme must be one of {sorted(SCHEMES)}, "
                             f"got {par['scheme']!r}")
        if par["fidelity"] not in fidelity.FIDELITIES:
            raise ValueError(f"parameter fidelity must be one of {sorted(fidelity.FIDELITIES)}, "
                             f"got {par['fidelity']!r}")
        for name in ("theta0", "omega0"):
            if not math.isfinite(float(par[name])):
                raise ValueError(f"parameter {name} must be finite, got {par[name]!r}")
        params = PendulumParams(**{k: par[k] for k in GEOMETRY_MATERIAL}).validate()
        accuracy = from_experiment(float(par["theta_tol"]), "theta_tol" in setup["explicit"],
                                   setup["tolerance"], setup["start"], setup["stop"])
        return fidelity.make_model(par["fidelity"], params, float(par["theta0"]),
                                   float(par["omega0"]), SolverOptions(scheme=par["scheme"]),
                                   accuracy=accuracy, Mz_max=float(par["Mz_max"]))

    def do_step(self, current_time, step_size):
        """One communication step: the model advances by step_size [s] with Mz held; False (Discard,
        logged, state kept) when it cannot."""
        if self.model is None:
            self._log("doStep refused: the model is not initialized"
                      + (f" ({self.init_error})" if self.init_error else ""), Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0):
            self._log(f"doStep refused: step size must be finite and > 0, got {step_size!r}; "
                      "state unchanged", Fmi2Status.discard)
            return False
        if not (math.isfinite(current_time)
                and abs(current_time - self.time) <= 1e-9 * max(1.0, abs(self.time))):
            self._log(f"doStep refused: communication point {current_time!r} does not match "
                      f"the FMU time {self.time!r}; state unchanged", Fmi2Status.discard)
            return False
        if not math.isfinite(self.Mz):
            self._log(f"doStep refused: input Mz must be finite, got {self.Mz!r}; "
                      "state unchanged", Fmi2Status.discard)
            return False
        try:
            # atomic for every fidelity (stepping.SteppedModel; tests/test_fmu_errors.py checks
            # the state bit for bit after failures), so no second snapshot here
            self.model.advance(self.Mz, step_size, self._dt_max)
        except Exception as e:
            kind = e.kind if isinstance(e, StepFailure) else type(e).__name__
            self._log(f"doStep discarded at t = {self.time!r}, H = {step_size!r} ({kind}: {e}); "
                      "state restored to the start of the step", Fmi2Status.discard)
            return False
        self.time = current_time + step_size
        self._log_events()
        self._changed()
        return True

    def _log_events(self):
        """Hand-overs of fidelity auto (auto.py), logged at Info level as they happen."""
        events = getattr(self.model, "events", None)
        while events:
            t, old, new, why = events.pop(0)
            self._log(f"fidelity auto: {old + ' -> ' if old else ''}{new} at t = {t:.6g} s: {why}",
                      Fmi2Status.ok)

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"format": state_codec.FORMAT, "par": dict(self.par), "setup": dict(self.setup),
                "time": self.time, "Mz": self.Mz, "init_error": self.init_error,
                "model": None if self.model is None else self.model.get_state()}

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or state.get("format") != state_codec.FORMAT:
                reason = state.get("error") if isinstance(state, dict) else None
                raise ValueError(reason or "not a state of this FMU")
            model = self.model
            if state["model"] is None:
                model = None
            elif model is None or state["par"] != self.par or state["setup"] != self.setup:
                model = self._build(state["par"], state["setup"])  # part of the state
            if model is not None:
                model.set_state(state["model"])
        except Exception as e:
            self._log(f"setFMUstate failed, state unchanged: {e}", Fmi2Status.error)
            return
        self.model, self.par, self.setup = model, dict(state["par"]), dict(state["setup"])
        self._dt_max = float(self.par["dt_max"])
        self.time, self.Mz, self.init_error = state["time"], state["Mz"], state["init_error"]
        self._changed()

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return state_codec.to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        try:
            return state_codec.from_bytes(data)
        except state_codec.StateFormatError as e:  # reported by _set_fmu_state, which can log
            return {"format": "invalid", "error": str(e)}

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's XML plus units and the InitialUnknowns (calculated outputs and calculated
        parameters, as FMI 2.0 section 2.2.8 requires)."""
        root = super().to_xml(model_options)
        variables = root.find("ModelVariables")
        for sv in variables.findall("ScalarVariable"):
            unit = self._units.get(sv.get("name"))
            if unit is not None:
                sv.find("Real").set("unit", unit)
        units = Element("UnitDefinitions")
        for name in sorted(set(self._units.values())):
            SubElement(SubElement(units, "Unit", name=name), "BaseUnit",
                       {k: str(v) for k, v in UNITS[name].items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        structure = root.find("ModelStructure")
        initial = SubElement(structure, "InitialUnknowns")
        for i, sv in enumerate(variables.findall("ScalarVariable")):
            if (sv.get("causality") == "output" and sv.get("initial") == "calculated"
                    or sv.get("causality") == "calculatedParameter"):
                SubElement(initial, "Unknown", index=str(i + 1))
        return root
