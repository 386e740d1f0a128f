"""How hard a load strains the body: the quasi-static root strain of a torque and a hold angle.

The scenes' loads are sized with it (`pendulum_lab.scenes.DAMPED_TORQUE`, `DAMPED_HOLD`): the
strain a gauge at the rod root (`fmu_pendulum.body.outputs.ElasticOutputs.root_strain`) reads in
the linear static response, with inertia relief, to the drive torque and the body-frame gravity
at an angle. In a hold the drive balances gravity, so the relief vanishes.
"""
from __future__ import annotations

import numpy as np

from fmu_pendulum.body.corotation import rotate_by
from fmu_pendulum.body.geometry import make_mesh
from fmu_pendulum.body.material import NeoHookean
from fmu_pendulum.body.modes import ConstrainedSolver, frame_constraints
from fmu_pendulum.body.operators import assemble
from fmu_pendulum.body.outputs import ElasticOutputs
from fmu_pendulum.params import PendulumParams


class StaticBody(ElasticOutputs):
    """The body's linear static responses in its own frame, with the gauge outputs.

    Parameters
    ----------
    p : PendulumParams
        The body.
    """

    def __init__(self, p: PendulumParams):
        self.p, self.theta = p.validate(), 0.0
        self.mesh = make_mesh(p)
        self.ops = assemble(self.mesh, p)
        self.material = NeoHookean(p)
        self._solver = ConstrainedSolver(self.ops, frame_constraints(self.ops))
        self._u = np.zeros_like(self.ops.X)

    def displacement_vector(self) -> np.ndarray:
        """The body-frame displacement of the last `respond` [m]."""
        return self._u

    def respond(self, Mz: float, theta: float) -> np.ndarray:
        """The static response to the follower torque Mz [N m] and gravity at θ [rad].

        Parameters
        ----------
        Mz : float
            Drive torque [N m].
        theta : float
            Body angle [rad] (0: hanging).

        Returns
        -------
        ndarray, shape (n,)
            Body-frame displacement [m] with inertia relief.
        """
        f = Mz * self.ops.f_torque
        if self.p.gravity:
            f = f + rotate_by(self.ops.f_grav * (self.p.g_eff / self.p.g), -theta)
        self._u = self._solver.solve(f)[:, 0]
        return self._u


def quasi_static_root_strain(p: PendulumParams, Mz: float = 0.0, theta: float = 0.0,
                             body: StaticBody | None = None) -> float:
    """The root strain [-] of the static response to Mz [N m] and gravity at θ [rad].

    Parameters
    ----------
    p : PendulumParams
        The body.
    Mz : float
        Drive torque [N m].
    theta : float
        Body angle [rad].
    body : StaticBody, optional
        A body of p built before (saves the mesh and the factorization).

    Returns
    -------
    float
        What the rod-root gauge pair reads [-].
    """
    body = body or StaticBody(p)
    body.respond(Mz, theta)
    return body.root_strain()
