"""User models that claim the region engine's structured path (``structured=True``): the
examples' claims hold and their regions equal the generic path's and the built-in models'
within 1e-9, at a fraction of the step maps; a claim that does not hold is refused, naming
the promise, symbolically before building or on samples when the model is made."""

import dataclasses

import numpy as np
import pytest
import sympy as sp

import stepreach

pytest.importorskip("sympy")
um = pytest.importorskip("stepreach.usermodel")

from helpers import example  # noqa: E402
from test_usermodel import assert_regions_close  # noqa: E402


pytestmark = pytest.mark.usefixtures("user_model_cache")


def generic(d):
    """The same definition without the claim: the generic path."""
    return dataclasses.replace(d, name=d.name + "_generic", structured=False)


CASES = {
    "ip": (
        lambda ex: ex.IP,
        dict(p_max=0.25, t_min=0.5),
        lambda: stepreach.IP(p_max=0.25, t_min=0.5),
        dict(target=0.3, grid=16, state=(0, 1)),
    ),
    "lip": (
        lambda ex: ex.LIP,
        dict(t_min=0.3, x_max=0.8),
        lambda: stepreach.LIP(t_min=0.3, x_max=0.8),
        # from 0.1: near rest the generic path (the built-in LIP's with path="generic" as
        # well) ends C_1 of the target 0.2 at 9.6e-4, where the structured path finds ~1e-9
        # (the closed form: any v0 > 0 reaches 0.2 with a long enough step time); and for the
        # target 0, at v0 = 0 the structured path keeps a zero-width step-length piece at
        # 1e-12 that the generic one does not. Both are the engine's, not the model's.
        dict(target=0.2, grid=8, state=(0.1, 1), max_steps=8),
    ),
    "legmass": (
        lambda ex: ex.MIRROR,
        dict(mass_ratio=0.3, p_max=0.25, t_min=0.5),
        lambda: stepreach.LegMass(mass_ratio=0.3, law="mirror", p_max=0.25, t_min=0.5),
        dict(target=0.3, grid=6, state=(0, 1.5)),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_structured_examples_match_the_generic_path_and_the_builtin(name):
    get, kw, builtin, reg_kw = CASES[name]
    d = get(example(name))
    assert d.structured is True
    target = reg_kw.pop("target")
    s = stepreach.compute_regions(um.UserModel(d, **kw), target, progress=False, **reg_kw)
    g = stepreach.compute_regions(um.UserModel(generic(d), **kw), target, progress=False, **reg_kw)
    b = stepreach.compute_regions(builtin(), target, progress=False, **reg_kw)
    assert_regions_close(s, g)
    assert_regions_close(s, b)
    # the structured path answered (step maps counted, not timed): near the built-in's count
    assert s.stats["evals"] * 4 < g.stats["evals"]
    assert s.stats["evals"] <= 2 * b.stats["evals"]


IP = example("ip")
PH0, PH1 = IP.IP.phases
FALSE_CLAIMS = {
    # a path margin of phase 1 that falls along the flow (not smallest at the start)
    "falls": (
        [PH0, dataclasses.replace(PH1, path={"compression_2": 2 - IP.theta})],
        r"structured: phase 1's path margin 'compression_2' falls along the flow",
    ),
    # phase 0's end event comes earlier for a longer step
    "early": (
        [dataclasses.replace(PH0, end=um.Event(IP.theta + IP.alpha - 1, +1)), PH1],
        r"structured: phase 0's end event grows with x_st .* a larger x_st must end phase 0 later",
    ),
    # phase 0's end event rising through 0 and falling back (for short steps): the structured
    # path's search of the recorded phase 0 for its first crossing would be wrong
    "wobble": (
        [
            dataclasses.replace(PH0, end=um.Event(IP.theta - IP.alpha + sp.sin(20 * um.t) / 5, +1)),
            PH1,
        ],
        r"structured: phase 0's end event falls back through 0 .* it must rise through 0 once",
    ),
    # phase 1 without an equilibrium at the section
    "push": (
        [
            PH0,
            dataclasses.replace(
                PH1, dynamics=um.Lagrangian(IP.rate**2 / 2 - sp.cos(IP.theta) + IP.theta / 10)
            ),
        ],
        r"structured: phase 1 has no equilibrium at the section",
    ),
}


@pytest.mark.parametrize("name", sorted(FALSE_CLAIMS))
def test_a_claim_that_fails_on_samples_is_refused_naming_the_promise(name):
    phases, message = FALSE_CLAIMS[name]
    d = dataclasses.replace(IP.IP, name=f"ip_{name}", phases=phases)
    with pytest.raises(stepreach.InvalidArgument, match=message):
        um.UserModel(d)
    um.UserModel(generic(d))  # without the claim: a model like any other


def test_the_lead_law_cannot_claim_the_structured_path():
    lm = example("legmass")
    assert lm.LEAD.structured is False  # its stance depends on the step length
    with pytest.raises(
        um.DefinitionError, match=r"structured: phase 0 must not use the controls; it uses x_st"
    ):
        um.UserModel(dataclasses.replace(lm.LEAD, name="lead_s", structured=True))


def test_the_section_start_of_rest_is_on_the_stable_manifold():
    """The curve of q1 = 0 starts 1e-6 before the section on the stable manifold of the
    upright equilibrium (from the Jacobian of phase 1 by differences; for the IP
    theta' = -theta there, to O(theta^3)): the regions of the target 0, every step of which
    lands on that curve, equal the built-in IP's."""
    ip = example("ip")
    s = stepreach.compute_regions(
        um.UserModel(ip.IP, p_max=0.25, t_min=0.5), 0.0, grid=8, state=(0, 1), progress=False
    )
    b = stepreach.compute_regions(
        stepreach.IP(p_max=0.25, t_min=0.5), 0.0, grid=8, state=(0, 1), progress=False
    )
    assert_regions_close(s, b)
    assert np.all(np.isfinite(s.C_inf))
