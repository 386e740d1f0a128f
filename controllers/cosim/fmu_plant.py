"""The FEM pendulum FMU behind the plant interface of `controllers.cosim.plants`, through fmpy.

`FMUPlant` does not import `fmu_pendulum` unless it must compute the mass properties itself, so a
master process runs the FMU's packaged copy of the model, as any other importer would.
"""
from __future__ import annotations

from .fmi import FMI2_ERROR, convert_value, extracted_copy, fmi_callbacks
from .plants import PlantStepError

FMU_NAME_THETA, FMU_NAME_OMEGA, FMU_NAME_TORQUE = "theta", "omega", "Mz"
# names of the mass properties if the FMU exposes them (calculated parameters or outputs)
FMU_MASS_NAMES = ("mass", "inertia", "l_com")


class FMUPlant:
    """An FMI 2.0 co-simulation FMU (the FEM pendulum) driven through fmpy's `FMU2Slave`.

    parameters: {name: value} for any parameter of the FMU (type taken from the modelDescription;
    unknown names raise ValueError listing the valid ones; strings such as "0.06" or "false" from a
    command line are converted to that type). The FMU's log messages are kept in `self.log` as
    (status, category, message) and quoted when a step fails; logging_on stays True unless you
    know the FMU reports errors without it (pythonfmu delivers nothing with logging off, so a
    failed initialization would go unnoticed until the first step).

    All instances of one .fmu share one extracted copy (kept until the process exits): the FMU's
    Python modules are imported once per process from the first copy, so deleting it while the
    process lives would break any import the model does later.

    Parameters
    ----------
    fmu_path : str or path
        The .fmu file.
    parameters : dict, optional
        name -> value of FMU parameters.
    instance_name : str
        fmi2Instantiate's instance name.
    logging_on : bool
        fmi2Instantiate's loggingOn.
    """

    def __init__(self, fmu_path, parameters: dict | None = None, instance_name: str = "pendulum",
                 logging_on: bool = True):
        from fmpy import read_model_description

        self.fmu_path = str(fmu_path)
        self.md = read_model_description(self.fmu_path)
        if self.md.coSimulation is None:
            raise ValueError(f"{self.fmu_path} has no co-simulation interface")
        self.variables = {v.name: v for v in self.md.modelVariables}
        for name in (FMU_NAME_THETA, FMU_NAME_OMEGA, FMU_NAME_TORQUE):
            if name not in self.variables:
                raise ValueError(f"{self.fmu_path} has no variable {name!r}")
        settable = sorted(v.name for v in self.md.modelVariables if v.causality == "parameter")
        self.parameters = {}
        for name, value in (parameters or {}).items():
            if name not in settable:
                raise ValueError(f"FMU {self.md.modelName} has no parameter {name!r}; "
                                 f"parameters are: {', '.join(settable)}")
            self.parameters[name] = convert_value(self.variables[name], value)
        self.instance_name, self.logging_on = instance_name, logging_on
        self.log: list[tuple[int, str, str]] = []
        self._unzipdir = extracted_copy(self.fmu_path)
        self._fmu = None
        self._initialized = False
        self._vr = {n: self.variables[n].valueReference
                    for n in (FMU_NAME_THETA, FMU_NAME_OMEGA, FMU_NAME_TORQUE)}
        shown = ", ".join(f"{k}={v}" for k, v in self.parameters.items())
        self.description = f"FMU {self.md.modelName} ({shown or 'default parameters'})"

    # -- lifecycle -----------------------------------------------------------------------------
    def _setup_and_initialize(self, t0: float):
        """setupExperiment, the parameters in initialization mode, exitInitializationMode."""
        self._fmu.setupExperiment(startTime=float(t0))
        self._fmu.enterInitializationMode()
        for name, value in self.parameters.items():
            self._set(name, value)
        self._fmu.exitInitializationMode()

    def initialize(self, t0: float = 0.0):
        """Instantiate, set the parameters and leave initialization mode (once).

        Parameters
        ----------
        t0 : float
            Start time [s] of the experiment.

        Raises
        ------
        PlantStepError
            The FMU refused to initialize (the log's messages are quoted).
        """
        if self._initialized:
            return
        if self._unzipdir is None:
            raise RuntimeError("this FMU plant was closed; make a new one")
        from fmpy.fmi2 import FMU2Slave

        self._cb = fmi_callbacks(self.log)  # referenced for the lifetime of the instance
        self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                              modelIdentifier=self.md.coSimulation.modelIdentifier,
                              instanceName=self.instance_name)
        try:
            self._fmu.instantiate(callbacks=self._cb, loggingOn=self.logging_on)
            self._setup_and_initialize(t0)
        except Exception as exc:
            self.close()
            raise self._initialization_error(exc) from exc
        self._initialized = True
        self._check_initialization_log()

    def _initialization_error(self, exc: Exception) -> PlantStepError:
        return PlantStepError(f"FMU initialization failed: {exc}{self._log_tail()}")

    def _check_initialization_log(self):
        """pythonfmu ignores the return of exit_initialization_mode, so a model that could not be
        built shows only as an Error in the log (and a refused first step): fail here instead."""
        errors = [m for status, _, m in self.log if status >= FMI2_ERROR]
        if errors:
            self.close()
            raise PlantStepError("FMU initialization failed: " + " | ".join(errors[-3:]))

    def _set(self, name, value):
        var = self.variables[name]
        vr = [var.valueReference]
        if var.type == "Real":
            self._fmu.setReal(vr, [value])
        elif var.type in ("Integer", "Enumeration"):
            self._fmu.setInteger(vr, [value])
        elif var.type == "Boolean":
            self._fmu.setBoolean(vr, [value])
        elif var.type == "String":
            self._fmu.setString(vr, [value])
        else:  # pragma: no cover - FMI 2 has no other scalar types
            raise ValueError(f"cannot set {name} of type {var.type}")

    def close(self):
        """Terminate and free the instance (idempotent); the plant cannot be used again."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            if self._initialized:
                try:
                    fmu.terminate()
                except Exception:  # an FMU in error state may refuse; freeing is what matters
                    pass
            try:
                fmu.freeInstance()
            except Exception:
                pass
        self._initialized = False
        self._unzipdir = None

    def __del__(self):  # pragma: no cover - safety net only; masters call close()
        try:
            self.close()
        except Exception:
            pass

    # -- stepping --------------------------------------------------------------------------------
    def outputs(self):
        """The measured outputs now.

        Returns
        -------
        tuple of float
            (θ [rad], ω [rad/s]).
        """
        th, om = self._fmu.getReal([self._vr[FMU_NAME_THETA], self._vr[FMU_NAME_OMEGA]])
        return th, om

    def get_real(self, names):
        """Values of Real variables.

        Parameters
        ----------
        names : list of str
            Variable names (e.g. energy).

        Returns
        -------
        list of float
        """
        return self._fmu.getReal([self.variables[n].valueReference for n in names])

    def extra_outputs(self, names):
        """Values of further outputs, as the master records them.

        Parameters
        ----------
        names : iterable of str
            Output names (e.g. tip_deflection [m], root_strain [-]).

        Returns
        -------
        list of float
        """
        return self.get_real(list(names))

    def modal_properties(self):
        """The first elastic mode of the FMU's body.

        Returns
        -------
        f1 : float
            First elastic frequency [Hz] (inf at rigid fidelity).
        kappa : float
            Tip compliance κ [m/(N m)] (0 at rigid fidelity).
        """
        if not self._initialized:
            raise RuntimeError("initialize the FMU before reading its modal properties")
        f1, kappa = self.get_real(["f1", "tip_compliance"])
        return f1, kappa

    def step(self, Mz: float, t: float, h: float):
        """Set the torque and do one communication step.

        Parameters
        ----------
        Mz : float
            Torque [N m], held over the step.
        t : float
            Current communication point [s].
        h : float
            Communication step [s].

        Raises
        ------
        PlantStepError
            The FMU did not return OK (the log's messages are quoted).
        """
        from fmpy.fmi1 import FMICallException

        n_log = len(self.log)
        try:
            self._fmu.setReal([self._vr[FMU_NAME_TORQUE]], [float(Mz)])
            self._fmu.doStep(currentCommunicationPoint=float(t), communicationStepSize=float(h))
        except FMICallException as exc:
            raise PlantStepError(f"FMU step from t={t:.6g} s over h={h:.6g} s with Mz={Mz:.6g} "
                                 f"N m failed: {exc}{self._log_tail(n_log)}") from exc

    def _log_tail(self, start: int = 0) -> str:
        msgs = [m for _, _, m in self.log[start:]][-5:]
        return ("; FMU log: " + " | ".join(msgs)) if msgs else ""

    # -- model data ------------------------------------------------------------------------------
    def parameter_value(self, name):
        """The value a parameter runs with.

        Parameters
        ----------
        name : str
            An FMU parameter.

        Returns
        -------
        float, int, bool or str
            The override if given, else the modelDescription's start value.
        """
        if name in self.parameters:
            return self.parameters[name]
        return convert_value(self.variables[name], self.variables[name].start)

    def rigid_properties(self):
        """m, I, ℓ of the FMU's mesh and the effective g.

        Read from the FMU if it exposes them, else integrated over the mesh built from the same
        parameters (fmu_pendulum.rigid.RigidProperties.from_mesh).

        Returns
        -------
        fmu_pendulum.rigid.RigidProperties
        """
        # after initialization the FMU has imported its packaged fmu_pendulum; importing it only
        # now means this process uses that same copy rather than shadowing it with another
        if not self._initialized:
            raise RuntimeError("initialize the FMU before reading its mass properties")
        from fmu_pendulum.rigid import RigidProperties

        params = self.pendulum_params()
        if all(n in self.variables for n in FMU_MASS_NAMES):
            m, inertia, l_com = self.get_real(list(FMU_MASS_NAMES))
            return RigidProperties(mass=m, inertia=inertia, l_com=l_com, g=params.g_eff)
        from fmu_pendulum.body.geometry import make_mesh

        return RigidProperties.from_mesh(make_mesh(params), params)

    def pendulum_params(self):
        """The FMU's geometry, material and switch values.

        Returns
        -------
        fmu_pendulum.params.PendulumParams
            Validated.
        """
        from dataclasses import fields

        from fmu_pendulum.params import PendulumParams

        kwargs = {}
        for f in fields(PendulumParams):
            if f.name in self.variables:
                kwargs[f.name] = self.parameter_value(f.name)
        return PendulumParams(**kwargs).validate()

    def initial_state(self):
        """The state the FMU starts from.

        Returns
        -------
        tuple of float
            (θ0 [rad], ω0 [rad/s]).
        """
        return tuple(float(self.parameter_value(n)) if n in self.variables else 0.0
                     for n in ("theta0", "omega0"))
