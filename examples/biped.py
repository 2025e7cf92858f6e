"""What the IP-type walking examples share (ip.py, legmass.py): the two controls with their
box limits, and the step's margins and outputs, named as the built-in models name them.

The step goes from mid-stance to heel-strike (push-off p along the trailing leg, then a plastic
impact), then on the new stance leg to the next mid-stance. Non-dimensional: m = l = g = 1.
"""

import sympy as sp

from stepreach.usermodel import Control, Margin, p_max, x_max, x_min

OUTPUTS = ["t_st", "t_2", "rate_minus", "rate_plus"]
BOX = ("push_off_min", "push_off_max", "step_length_min", "step_length_max")


def controls(x_st, p, p_cap):
    """Step length x_st in [x_min, x_max] (at most 2, the leg length's double) and push-off p
    in [0, p_max], with p_cap the push-off that a step never needs."""
    return [
        Control(x_st, range=(1e-9, 2), bounds=(sp.Max(x_min, 1e-9), x_max), cap=2),
        Control(p, range=(-1e3, 1e3), bounds=(0, p_max), cap=p_cap),
    ]


def margins(path):
    """The step's margins in the order of the built-in models: the controls' box, the stance
    constraint named ``path`` in each stance (``path_1``, ``path_2``), the step time, the
    impulse (the push-off keeps the trailing foot on the ground) and the fall back."""
    box = [Margin(n, n.rsplit("_", 1)[0], box=True) for n in BOX]
    return box + [
        Margin(f"{path}_1", "flight"),
        Margin("step_time", "step_time"),
        Margin("impulse", "impulse"),
        Margin(f"{path}_2", "flight"),
        Margin("fall_back", "fall_back", landing=True),
    ]


def static(x_st, p):
    """The box margins' values, from the controls alone."""
    return dict(zip(BOX, (p, p_max - p, x_st - x_min, x_max - x_st)))


def fields(x_st, p, p_cap, path):
    """The Definition's fields these give: controls, margins, outputs and static."""
    return dict(
        controls=controls(x_st, p, p_cap),
        margins=margins(path),
        outputs=OUTPUTS,
        static=static(x_st, p),
    )
