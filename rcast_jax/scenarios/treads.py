"""The RCAST paper's five treads (section 4): radius 9.80 cm, width 5.08 cm, grouser height 0.6 cm.

smooth; 9 straight grousers; 18 straight; 18 angled; semi-spherical with 18. The paper's findings on its
dry sand: 9 grousers give about 5x the smooth wheel's drawbar pull, 18 about +30 % over 9, with little
effect on sinkage, and no significant difference among the three 18-grouser treads. The paper does not
state the load or the grouser angle; ``ANGLED_DEG`` and the loads of the study are our choices.
"""
from __future__ import annotations

from rcast_jax.terramechanics import make_wheel

RADIUS, WIDTH, GROUSER_HEIGHT = 0.098, 0.0508, 0.006
ANGLED_DEG = 30.0  # not given in the paper


def five_treads():
    """(wheel_id, Wheel) of the five treads, in the paper's order."""
    return [
        ("smooth", make_wheel(RADIUS, WIDTH)),
        ("g9_straight", make_wheel(RADIUS, WIDTH, 9, GROUSER_HEIGHT)),
        ("g18_straight", make_wheel(RADIUS, WIDTH, 18, GROUSER_HEIGHT)),
        ("g18_angled", make_wheel(RADIUS, WIDTH, 18, GROUSER_HEIGHT, ANGLED_DEG)),
        ("g18_semi_spherical", make_wheel(RADIUS, WIDTH, 18, GROUSER_HEIGHT, 0.0, "semi_spherical")),
    ]
