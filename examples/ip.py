"""The paper's inverted-pendulum biped (IP) as a user model, from its Lagrangian.

Point-mass hip on a massless rigid leg of length 1 (m = l = g = 1): the hip is at
(sin theta, cos theta) over the stance foot, so L = theta'^2 / 2 - cos theta. A step goes from
mid-stance (theta = 0, rate theta0) to heel-strike at theta = alpha = asin(x_st / 2), where a
push-off impulse p along the trailing leg and a plastic heel-strike give
theta'+ = theta'- cos 2 alpha + p sin 2 alpha, then on the new leg from theta = -alpha to the
next mid-stance. Leg compression cos(theta) - theta'^2 >= 0 throughout (no flight).

Run: python examples/ip.py [--grid N]  (regions at the paper's limits, p_max 0.25, t_min 0.5)
"""

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

import biped
from stepreach.usermodel import Definition, End, Event, Lagrangian, Map, Phase, State
from stepreach.usermodel import t, t_min

theta = dynamicsymbols("theta")
rate = theta.diff(t)
theta0, x_st, p = sp.symbols("theta0 x_st p", real=True)
alpha = sp.asin(x_st / 2)  # the step angle

stance = Lagrangian(rate**2 / 2 - sp.cos(theta))
compression = sp.cos(theta) - rate**2
rate_plus = rate * sp.cos(2 * alpha) + p * sp.sin(2 * alpha)
fell = End(-sp.Abs(theta), outputs={"t_2": t}, margins={"fall_back": -(theta**2)})

IP = Definition(
    "ip_user",
    coordinates=[theta],
    state=State(theta0, range=(0, 10), unit="rad / sqrt(l/g)", interval=(0, 1)),
    **biped.fields(x_st, p, 1.2, "compression"),
    start={theta: 0, rate: theta0},
    structured=True,  # the region engine's structured path (checked, docs/your-model.md)
    phases=[
        Phase(
            stance,
            end=Event(theta - alpha, +1),
            path={"compression_1": compression},
            map=Map(
                {theta: -alpha, rate: rate_plus},
                outputs={"t_st": t, "rate_minus": rate, "rate_plus": rate_plus},
                margins={
                    "step_time": t - t_min,
                    "impulse": rate * sp.sin(2 * alpha) - p * sp.cos(2 * alpha),
                },
                require=[(rate_plus, "fall_back")],
            ),
            on_fail=End(0, outputs={"t_st": t}, margins={"step_time": t - t_min}),
        ),
        Phase(
            stance,
            end=Event(theta, +1),
            path={"compression_2": compression},
            fails=[Event(rate, -1, "fall_back", finish=fell)],
            finish=End(rate, outputs={"t_2": t}, margins={"fall_back": rate**2}),
            on_fail=End(-sp.Abs(theta), outputs={"t_2": t}),
        ),
    ],
)


def main(argv=None):
    import argparse

    import stepreach
    from stepreach.usermodel import UserModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=50)
    ap.add_argument("--plot", help="write the regions' figure to this .png")
    a = ap.parse_args(argv)
    ip = UserModel(IP, p_max=0.25, t_min=0.5)
    print("one step from theta0 = 0.42, x_st = 0.6, p = 0.1:", ip.step(0.42, 0.6, 0.1).state)
    reg = stepreach.compute_regions(ip, 0.3, grid=a.grid, state=(0, 1))
    for n in range(1, reg.nsteps + 1):
        print(f"C_{n}:", reg.C[n].tolist())
    print("C_inf converged at n =", reg.converged_at.C, "; kernel:", reg.kernel.tolist())
    if a.plot:
        from stepreach import plot

        plot.save(plot.regions_figure(reg), a.plot)
    return reg


if __name__ == "__main__":
    main()
