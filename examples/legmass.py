"""The IP biped with leg mass as a user model, from the Lagrangian of its two legs, under
either swing law ("mirror" or "lead").

Hip point mass M and two rigid legs of length 1, each of mass m with its centre of mass at b
from the hip and moment of inertia I = m k^2 about it; total mass M + 2m = 1, g = l = 1,
mass_ratio = m / M. The stance foot is at the origin; theta is the stance leg's angle from
vertical (hip at (sin theta, cos theta)) and phi the swing leg's (the unit vector from its
foot to the hip is (sin phi, cos phi)). A hip torque, tau on the swing leg and -tau on the
stance leg, holds the swing law phi = h(theta) (mirror: h = -theta; lead: h lags the mirror
before mid-stance and leads it after by lead * theta (alpha -/+ theta) / alpha): the sum of
the two Lagrange equations, where tau cancels, with phi = h(theta) gives theta''. At heel
strike a push-off p along the trailing leg, then the angular momentum about the new contact
is conserved and the legs swap. Constraints: the vertical ground force in stance and the
heel-strike impulse >= 0 (no torque limit here).

Run: python examples/legmass.py [--law lead] [--grid N]
"""

import sympy as sp
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

import biped
from stepreach.usermodel import Definition, End, Event, Map, MassMatrix, Param, Phase
from stepreach.usermodel import State, t, t_min

theta, phi = dynamicsymbols("theta phi")
rate = theta.diff(t)
theta0, x_st, p = sp.symbols("theta0 x_st p", real=True)
mu, b, k, lead = sp.symbols("mass_ratio b gyration lead", real=True)
alpha = sp.asin(x_st / 2)
M = 1 / (1 + 2 * mu)
m = mu * M
I = m * k**2


def bodies(th, ph):
    """(mass, inertia, position, rotation angle) of the hip and the two legs at (th, ph)."""
    hip = sp.Matrix([sp.sin(th), sp.cos(th)])
    leg = lambda a: sp.Matrix([sp.sin(a), sp.cos(a)])
    return [(M, 0, hip, th), (m, I, hip - b * leg(th), th), (m, I, hip - b * leg(ph), ph)]


def lagrangian():
    B = bodies(theta, phi)
    T = sum(ms * (r.diff(t).dot(r.diff(t))) / 2 + j * a.diff(t) ** 2 / 2 for ms, j, r, a in B)
    V = sum(ms * r[1] for ms, j, r, a in B)
    return T - V


def swing_law(law, phase):
    if law == "mirror":
        return -theta
    s = -1 if phase == 0 else 1  # (alpha - theta) before heel strike, (theta + alpha) after
    return -theta - lead * theta * (alpha + s * theta) / alpha


def lagrange_equations():
    """The mass matrix and forcing of the two legs' Lagrange equations, M (theta'', phi'') = F."""
    lm = LagrangesMethod(lagrangian(), [theta, phi])
    lm.form_lagranges_equations()
    return lm.mass_matrix, lm.forcing


def reduced(law, phase, equations):
    """The stance dynamics M_r theta'' = F_r: the two Lagrange equations summed (the hip
    torque cancels), with phi = h(theta); and the swing law h."""
    Mm, F = equations
    h = swing_law(law, phase)
    h1, h2 = sp.diff(h, theta), sp.diff(h, theta, 2)
    on_law = {phi.diff(t): h1 * rate, phi: h}
    Mr = (Mm[0, 0] + Mm[1, 0] + (Mm[0, 1] + Mm[1, 1]) * h1).subs(on_law)
    Fr = (F[0] + F[1] - (Mm[0, 1] + Mm[1, 1]) * h2 * rate**2).subs(on_law)
    return Mr, Fr, h


def along_law(expr, h, acc):
    """expr of (theta, phi and their rates) on the swing law, theta'' = acc."""
    expr = expr.subs(phi, h).doit()
    return expr.subs(theta.diff(t, 2), acc)


def momenta(th, thd, phd, about=(0, 0)):
    """Vertical momentum and angular momentum about ``about`` (clockwise, with theta) at angles
    th, ph with rates thd, phd (symbols substituted into the bodies' velocities)."""
    a, ad, c, cd = sp.symbols("sr_a sr_ad sr_c sr_cd")
    f, g = sp.Function("sr_f")(t), sp.Function("sr_g")(t)
    Py, L = 0, 0
    for ms, j, r, ang in bodies(f, g):
        v = r.diff(t)
        rr = r - sp.Matrix(about)
        Py += ms * v[1]
        L += ms * (rr[1] * v[0] - rr[0] * v[1]) + j * ang.diff(t)
    rep = {f.diff(t): ad, g.diff(t): cd}
    Py, L = Py.subs(rep).subs({f: a, g: c}), L.subs(rep).subs({f: a, g: c})
    return [e.subs({a: th[0], c: th[1], ad: thd, cd: phd}) for e in (Py, L)]


def definition(law="mirror"):
    eqs = lagrange_equations()
    dyn = [reduced(law, ph, eqs) for ph in (0, 1)]
    acc = [Fr / Mr for Mr, Fr, h in dyn]
    stance = [MassMatrix([[Mr]], [Fr]) for Mr, Fr, h in dyn]
    # the vertical ground force: the weight plus the masses' vertical accelerations
    normal = [
        along_law(
            1 + sum(ms * r[1].diff(t, 2) for ms, j, r, a in bodies(theta, phi)), dyn[ph][2], acc[ph]
        )
        for ph in (0, 1)
    ]
    # heel strike at theta = alpha: before it (phase 0's law) and per unit rate after it
    h0, h1 = dyn[0][2], dyn[1][2]
    hd0 = sp.diff(h0, theta).subs(theta, alpha)
    Py, Lo = momenta((alpha, h0.subs(theta, alpha)), rate, hd0 * rate)
    Lc = Lo + 2 * sp.sin(alpha) * Py + p * sp.sin(2 * alpha)
    hd1 = sp.diff(h1, theta).subs(theta, -alpha)
    Py1, L1 = momenta((-alpha, h1.subs(theta, -alpha)), 1, hd1)
    rate_plus = Lc / L1
    # phase 1 linearised at the upright: theta'' = omega^2 theta
    omega = sp.sqrt(sp.diff(acc[1], theta).subs({rate: 0}).subs(theta, 0))
    fell = End(
        -sp.Abs(theta) * omega, outputs={"t_2": t}, margins={"fall_back": -(theta**2) * omega**2}
    )
    return Definition(
        f"legmass_{law}_user",
        coordinates=[theta],
        state=State(theta0, range=(0, 10), interval=(0, 1.5)),
        **biped.fields(x_st, p, 1.5, "normal_force"),
        params=[
            Param(mu, 0.3, (0, 10)),
            Param(b, 0.5, (0, 1)),
            Param(k, 0.28867513459481287, (0, 1)),
        ]
        + ([Param(lead, 0.5, (0, 1))] if law == "lead" else []),
        start={theta: 0, rate: theta0},
        # the mirror law's stance does not depend on the step length: the structured path
        # (checked); the lead law's does, so it takes the generic path
        structured=law == "mirror",
        phases=[
            Phase(
                stance[0],
                end=Event(theta - alpha, +1),
                path={"normal_force_1": normal[0]},
                fails=[
                    Event(
                        rate,
                        -1,
                        "fall_back",
                        finish=End(
                            -(2 * alpha - theta),
                            outputs={"t_st": t},
                            margins={"step_time": t - t_min, "fall_back": -((alpha - theta) ** 2)},
                        ),
                    )
                ],
                map=Map(
                    {theta: -alpha, rate: rate_plus},
                    outputs={"t_st": t, "rate_minus": rate, "rate_plus": rate_plus},
                    margins={
                        "step_time": t - t_min,
                        "impulse": rate_plus * Py1 - Py - p * sp.cos(alpha),
                    },
                    require=[(rate_plus, "fall_back")],
                ),
                on_fail=End(
                    -(2 * alpha - theta), outputs={"t_st": t}, margins={"step_time": t - t_min}
                ),
            ),
            Phase(
                stance[1],
                end=Event(theta, +1),
                path={"normal_force_2": normal[1]},
                fails=[Event(rate, -1, "fall_back", finish=fell)],
                finish=End(rate, outputs={"t_2": t}, margins={"fall_back": rate**2}),
                on_fail=End(-sp.Abs(theta) * omega, outputs={"t_2": t}),
            ),
        ],
    )


MIRROR = definition("mirror")
LEAD = definition("lead")


def main(argv=None):
    import argparse

    import stepreach
    from stepreach.usermodel import UserModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", choices=("mirror", "lead"), default="mirror")
    ap.add_argument("--grid", type=int, default=50)
    a = ap.parse_args(argv)
    model = UserModel(MIRROR if a.law == "mirror" else LEAD, mass_ratio=0.3, p_max=0.25, t_min=0.5)
    print("one step from theta0 = 0.42, x_st = 0.6, p = 0.1:", model.step(0.42, 0.6, 0.1).state)
    reg = stepreach.compute_regions(model, 0.3, grid=a.grid, state=(0, 1.5))
    for n in range(1, reg.nsteps + 1):
        print(f"C_{n}:", reg.C[n].tolist())
    return reg


if __name__ == "__main__":
    main()
