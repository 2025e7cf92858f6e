"""The spring-loaded inverted pendulum (SLIP) as vibly defines it, as a one-control user
model (dimensional, SI units).

A point mass m on a massless spring leg (stiffness k, rest length L0), gravity g. The section
is the apex of flight (vertical speed 0) at a fixed total energy E; its state is the height
as a fraction of the energy, s = m g y / E. The control is the angle of attack alpha of the
leg from vertical: the foot is held at (x + L0 sin alpha, y - L0 cos alpha) during flight.
Phases: flight until the foot touches the ground; stance on the spring, force
k (L0 - l) along the leg, until it is back at its rest length (liftoff); flight to the next
apex. The step fails when the body reaches the ground, reverses in stance or lifts off
without rising (no apex after it: the step ends at liftoff, with the liftoff height as its
state, the limit of the apexes of the rising liftoffs next to it); a foot that starts below
the ground is a failed placement. Such a step still touches down at once (after
a fall of 1e-12 m, on a compressed leg) and runs on: it fails, but its landing continues that
of the placements next to it, as the region engine's searches need (they step across the
boundaries of the viable set). A viable placement (foot at or above the ground) is exact up
to that 1e-12 m.

Run: python examples/slip.py [--grid N] [--plot FILE.png]  (one step map and its energy
error; the viability kernel, C_n to the default apex height y = 0.85 m, the feasible angles
of attack that keep the SLIP in the kernel, and their figure)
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
clearance = s0 * E / (m * g) - L0 * sp.cos(alpha)  # the foot's height at the apex
TOUCH = 1e-12  # [m] a foot at or below the ground touches down after this fall
fail = End(apex_state)
on_ground = Event(y, -1, "fall_back")

SLIP = Definition(
    "slip_user",
    coordinates=[x, y],
    state=State(s0, range=(0.01, 0.999), unit="m g y / E", interval=(0.1, 0.999)),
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
    margins=[
        Margin("foot_clearance", "placement"),
        Margin("forward_speed", "fall_back"),
        Margin("rising", "fall_back"),
    ],
    outputs=["t_touchdown", "t_stance", "energy"],
    static={"foot_clearance": clearance},
    phases=[
        Phase(
            flight,
            end=Event(y - L0 * sp.cos(alpha) - sp.Min(0, clearance - TOUCH), -1),
            fails=[on_ground],
            map=Map({x: -L0 * sp.sin(alpha), y: y, xd: xd, yd: yd}, outputs={"t_touchdown": t}),
            on_fail=fail,
        ),
        Phase(
            stance,
            end=Event(leg - L0, +1),
            fails=[on_ground],
            path={"forward_speed": xd + 1e-5},
            # no apex after a liftoff that is not rising: the step ends there, its state the
            # liftoff height (the apex height of the liftoffs next to it)
            map=Map(
                {x: x, y: y, xd: xd, yd: yd},
                outputs={"t_stance": t},
                margins={"rising": yd},
                require=[(yd, "fall_back")],
            ),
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


#: the default apex: height 0.85 m at forward speed 5.5 m/s, s = m g y / E
APEX_HEIGHT = 0.85


def main(argv=None):
    import argparse

    import numpy as np

    import stepreach
    from stepreach.usermodel import UserModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=40)
    ap.add_argument("--plot", help="write the viable state-action set's figure to this .png")
    a = ap.parse_args(argv)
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
    pv = slip.param_values
    target = pv["m"] * pv["g"] * APEX_HEIGHT / pv["E"]
    state = slip.state_interval
    reg = stepreach.compute_regions(slip, target, grid=a.grid, state=state, progress=False)
    print(f"target apex height y = {APEX_HEIGHT} m: s = {target:.12g}")
    for n in range(1, reg.nsteps + 1):
        print(f"C_{n}:", reg.C[n].tolist())
    print("C_inf converged at n =", reg.converged_at.C)
    print("viability kernel:", reg.kernel.tolist(), "; iterations:", reg.kernel_iterations)
    # the angles of attack that keep the SLIP in the kernel: one step into it, from each
    # state (kernel as the target: the viable state-action set)
    keep = stepreach.compute_regions(
        slip, reg.kernel, grid=a.grid, state=state, max_steps=1, kernel=False, progress=False
    )
    print("feasible angles of attack [deg] that keep it in the kernel, at")
    for s_i, al in zip(keep.grid, keep.extended["alpha"][1]):
        if len(al):
            print(f"  s = {s_i:.4f}:", np.round(np.degrees(al), 4).tolist())
    if a.plot:
        from stepreach import plot

        fig = plot.state_action_figure(
            keep,
            state_label=r"$s = m g y / E$  (apex height)",
            control_label=r"$\alpha$  (angle of attack) [rad]",
            title="SLIP: viable state-action set (steps into the viability kernel)",
        )
        plot.save(fig, a.plot)
    return argparse.Namespace(model=slip, step=r, regions=reg, keep=keep)


if __name__ == "__main__":
    main()
