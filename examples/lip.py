"""The linear inverted pendulum (LIP) as a user model, from Newton's law for a point mass on a
telescopic leg that keeps it at height 1 (m = g = 1, hip height 1).

The leg force acts along the leg (from the foot at the origin to the hip at (x, 1)); holding
the height needs a vertical component of g, so its horizontal component is x: the mass matrix
form M x'' = F with M = 1, F = x. A step goes from mid-stance (x = 0, speed v0) for the step
time T; then the new foot lands X ahead of the old one (x -> x - X, which must put it ahead
of the hip) and the hip goes on to the next mid-stance over it.

Run: python examples/lip.py [--grid N]  (stopping regions, target 0, t_min 0.3, x_max 0.8)
"""

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

from stepreach.usermodel import Control, Definition, End, Event
from stepreach.usermodel import Map, Margin, MassMatrix, Phase, State
from stepreach.usermodel import t, t_min, x_max, x_min

x = dynamicsymbols("x")
v = x.diff(t)
v0, X, T = sp.symbols("v0 X T", real=True)

stance = MassMatrix([[1]], [x])
fell = End(-sp.Abs(x), outputs={"t_2": t}, margins={"fall_back": -(x**2)})

LIP = Definition(
    "lip_user",
    coordinates=[x],
    state=State(v0, range=(0, 10), unit="sqrt(g z0)", interval=(0, 1)),
    controls=[
        Control(X, range=(0, 2), bounds=(x_min, x_max), cap=2),
        Control(
            T,
            range=(1e-9, 100),
            bounds=(
                sp.Max(t_min, 1e-9),
                sp.Piecewise((sp.Min(100, sp.asinh(x_max / v0)), v0 > 0), (100, True)),
            ),
            cap=100,
        ),
    ],
    start={x: 0, v: v0},
    margins=[
        Margin("step_length_min", "step_length", box=True),
        Margin("step_length_max", "step_length", box=True),
        Margin("step_time", "step_time", box=True),
        Margin("placement", "placement"),
        Margin("fall_back", "fall_back", landing=True),
    ],
    outputs=["x_T", "v_T", "t_2"],
    static={"step_length_min": X - x_min, "step_length_max": x_max - X, "step_time": T - t_min},
    # the structured path (checked); phase 1 starts at x(T) - X >= -2 (X <= 2), so below -2.5
    # no step starts
    structured=True,
    config_min=-2.5,
    phases=[
        Phase(
            stance,
            end=Event(t - T, +1),
            map=Map(
                {x: x - X, v: v},
                outputs={"x_T": x, "v_T": v},
                margins={"placement": X - x},
                require=[(X - x, "placement"), (v, "fall_back")],
            ),
            on_fail=End(0),
        ),
        Phase(
            stance,
            end=Event(x, +1),
            fails=[Event(v, -1, "fall_back", finish=fell)],
            finish=End(v, outputs={"t_2": t}, margins={"fall_back": v**2}),
            ends={"placement": End(v, outputs={"t_2": t})},
            on_fail=End(-sp.Abs(x), outputs={"t_2": t}),
        ),
    ],
)


def main(argv=None):
    import argparse

    import stepreach
    from stepreach.usermodel import UserModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=50)
    a = ap.parse_args(argv)
    lip = UserModel(LIP, t_min=0.3, x_max=0.8)
    print("one step from v0 = 0.5, X = 0.5, T = 0.4:", lip.step(0.5, 0.5, 0.4).state)
    reg = stepreach.compute_regions(lip, 0.0, grid=a.grid, state=(0, 1), max_steps=8)
    for n in range(1, reg.nsteps + 1):
        print(f"C_{n}:", reg.C[n].tolist())
    return reg


if __name__ == "__main__":
    main()
