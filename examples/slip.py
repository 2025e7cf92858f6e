"""The spring-loaded inverted pendulum (SLIP) as vibly defines it, as a one-control user
model (dimensional, SI units).

A point mass m on a massless spring leg (stiffness k, rest length L0), gravity g. The section
is the apex of flight (vertical speed 0) at a fixed total energy E; its state is the height
as a fraction of the energy, s = m g y / E. The control is the angle of attack alpha of the
leg from vertical: the foot is held at (x + L0 sin alpha, y - L0 cos alpha) during flight.
Phases: flight until the foot touches the ground; stance on the spring, force
k (L0 - l) along the leg, until it is back at its rest length (liftoff); flight to the next
apex. The step fails when the body reaches the ground or reverses in stance; a foot that
starts below the ground is a failed placement.

Run: python examples/slip.py  (one step map and its energy error; regions need two controls)
"""

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

from stepreach.usermodel import Control, Definition, End, Event, Map
from stepreach.usermodel import Margin, MassMatrix, Param, Phase, State
from stepreach.usermodel import t

x, y = dynamicsymbols("x y")
xd, yd = x.diff(t), y.diff(t)
s0, alpha = sp.symbols("s0 alpha", real=True)
m, k, L0, g, E = sp.symbols("m k L0 g E", positive=True)

flight = MassMatrix([[m, 0], [0, m]], [0, -m * g])
leg = sp.sqrt(x**2 + y**2)  # stance: the foot at the origin
spring = k * (L0 - leg) / leg
stance = MassMatrix([[m, 0], [0, m]], [spring * x, spring * y - m * g])
apex_state = m * g * y / E
fail = End(apex_state)
on_ground = Event(y, -1, "fall_back")

SLIP = Definition(
    "slip_user",
    coordinates=[x, y],
    state=State(s0, range=(0.01, 0.999), unit="m g y / E", interval=(0.1, 1)),
    controls=[
        Control(alpha, range=(-1.5, 1.5), bounds=(-sp.pi / 18, 7 * sp.pi / 18), cap=1.5, unit="rad")
    ],
    params=[
        Param(m, 80.0, (1e-3, 1e6), "kg"),
        Param(k, 8200.0, (1e-3, 1e9), "N/m"),
        Param(L0, 1.0, (1e-3, 1e3), "m"),
        Param(g, 9.81, (1e-3, 1e3), "m/s^2"),
        Param(E, 1877.08, (1e-3, 1e9), "J"),
    ],
    start={x: 0, y: s0 * E / (m * g), xd: sp.sqrt(2 * E * (1 - s0) / m), yd: 0},
    margins=[Margin("foot_clearance", "placement"), Margin("forward_speed", "fall_back")],
    outputs=["t_touchdown", "t_stance", "energy"],
    static={"foot_clearance": s0 * E / (m * g) - L0 * sp.cos(alpha)},
    phases=[
        Phase(
            flight,
            end=Event(y - L0 * sp.cos(alpha), -1),
            fails=[on_ground],
            map=Map({x: -L0 * sp.sin(alpha), y: y, xd: xd, yd: yd}, outputs={"t_touchdown": t}),
            on_fail=fail,
        ),
        Phase(
            stance,
            end=Event(leg - L0, +1),
            fails=[on_ground],
            path={"forward_speed": xd + 1e-5},
            map=Map({x: x, y: y, xd: xd, yd: yd}, outputs={"t_stance": t}),
            on_fail=fail,
        ),
        Phase(
            flight,
            end=Event(yd, -1),
            fails=[on_ground],
            finish=End(apex_state, outputs={"energy": m * g * y + m * (xd**2 + yd**2) / 2}),
            on_fail=fail,
        ),
    ],
)


def main(argv=None):
    from stepreach.usermodel import UserModel

    slip = UserModel(SLIP)
    r = slip.step(0.6, 0.5)
    print(
        "apex state after one step from s = 0.6, alpha = 0.5 rad:",
        float(r.state),
        "; energy error [J]:",
        float(r.outputs["energy"] - 1877.08),
        "; failure:",
        r.failure,
    )
    return r


if __name__ == "__main__":
    main()
