"""The toed foot as design variables (issue 21, item 4): five numbers -> a `FootParams`.

Co-design (`--codesign foot`, gait.space) appends these variables to the gait's design vector, in
this order. Their neutral values are the paper's foot (section 2.1), so a co-designed design at its
neutral foot walks as the paper's foot does. The outline's width stays the paper's 78 mm, and so do
the gaps between the toes (2 mm: the paper's 78 mm less its 22 + 4 x 12 mm of toes, over 4 gaps).

- big_toe_width_ratio: big-toe width / foot width; the four lesser toes share what is left equally.
- toe_length_m: length of the toes in front of the heel plate (two segments each), m.
- heel_ratio: heel plate length / foot length. The foot's length follows from the two:
  length = toe_length / (1 - heel_ratio). (The paper's own "heel ratio" is the inverse, length /
  heel = 1.295; its human range 1.196-1.426 is heel_ratio 0.70-0.84.)
- ankle_position_ratio: distance from the heel's back edge to the ankle axis / foot length.
- toe_stiffness_scale: both toe springs times this (the paper's 0.52 and 0.26 N*mm/deg at 1).

The plates keep the paper's material: the heel's and the toes' masses scale with their lengths
(the paper's foot: heel 30 g over 95 mm, toes 10 g over 28 mm), so a longer foot is not lighter
per millimetre. The MJCF writer and the per-walk model fields (robot.foot_fields) both take the
resulting FootParams, so a co-designed foot and a model compiled from it are the same foot.
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import check_number
from .parameters import FootParams, toed_foot

_PAPER = toed_foot()
#: The paper's gap between neighbouring toes, m (78 mm less 70 mm of toes, over 4 gaps): kept fixed.
TOE_GAP_M = (_PAPER.width_m - sum(_PAPER.toe_widths_m)) / (len(_PAPER.toe_widths_m) - 1)

#: Co-design variables: name, unit, default bounds (low, high), neutral value (the paper's foot).
FOOT_VARIABLES = (
    ("big_toe_width_ratio", "-", (0.15, 0.45), _PAPER.toe_widths_m[0] / _PAPER.width_m),
    ("toe_length_m", "m", (0.020, 0.040), _PAPER.toe_length_m),
    ("heel_ratio", "-", (0.72, 0.82), _PAPER.heel_length_m / _PAPER.length_m),
    ("ankle_position_ratio", "-", (0.25, 0.45), _PAPER.ankle_from_heel_back_m / _PAPER.length_m),
    ("toe_stiffness_scale", "-", (0.0, 4.0), 1.0),
)
#: Why each default bound is where it is (one line each; docs/codesign.md repeats them).
FOOT_BOUND_REASONS = {
    "big_toe_width_ratio": "issue 21's sweep range; at 0.15 the big toe is as narrow as a lesser toe (11.7 mm), "
                           "at 0.45 the lesser toes are still 8.7 mm wide",
    "toe_length_m": "the paper's 28 mm +-8 mm: 10-20 mm segments, each longer than its 4 mm contact capsule",
    "heel_ratio": "the paper's 0.772 +-0.05, inside the human range its refs give (0.70-0.84); the foot is "
                  "then 71-222 mm long",
    "ankle_position_ratio": "the paper's 0.325 +-0.1: the 32 mm ankle servo stays on the heel plate for every "
                            "heel ratio and toe length in bounds",
    "toe_stiffness_scale": "free toes (0) to four times the paper's springs, issue 21 item 3's range",
}
#: The ranges a `[robot.foot]` bound may take, in the variable's unit (inclusive): where the foot
#: still has the paper's structure (five toes of positive width, two segments longer than their
#: capsules, the ankle on the heel plate).
FOOT_RANGES = {
    "big_toe_width_ratio": (0.05, 0.65),
    "toe_length_m": (0.010, 0.080),
    "heel_ratio": (0.50, 0.90),
    "ankle_position_ratio": (0.05, 0.85),
    "toe_stiffness_scale": (0.0, 20.0),
}
#: The foot variables' names and neutral values (the paper's foot), in FOOT_VARIABLES' order.
FOOT_VARIABLE_NAMES = tuple(v[0] for v in FOOT_VARIABLES)
FOOT_NEUTRAL = tuple(v[3] for v in FOOT_VARIABLES)
#: The heel ratio of the short foot: the low end of its default bounds, a 100 mm foot (toes 28 mm).
SHORT_HEEL_RATIO = FOOT_VARIABLES[FOOT_VARIABLE_NAMES.index("heel_ratio")][2][0]
#: Where a co-design's prior designs start the foot (`[robot] foot_start`), FOOT_VARIABLES' order:
#: "paper", the paper's 123 mm foot (FOOT_NEUTRAL); "short", the same with the heel ratio at
#: SHORT_HEEL_RATIO. From the short foot the co-design's gaits walked further under new draws than
#: the gaits found on the paper's foot, in the median and the mean over twelve seeds; from the paper's
#: foot they did not (BENCHMARKS.md, "The co-design over twelve seeds").
FOOT_STARTS = {
    "paper": FOOT_NEUTRAL,
    "short": tuple(SHORT_HEEL_RATIO if name == "heel_ratio" else v for name, v in zip(FOOT_VARIABLE_NAMES, FOOT_NEUTRAL)),
}
DEFAULT_FOOT_START = "short"


def foot_params(values, base: FootParams = _PAPER) -> FootParams:
    """The foot of co-design values (FOOT_VARIABLES order); the rest of `base` (width, thickness, hinge
    range, damping) unchanged. A one-line InputError naming the variable when a value is outside
    FOOT_RANGES (errors.check_number)."""
    values = [float(v) for v in values]
    if len(values) != len(FOOT_VARIABLES):
        raise ValueError(f"foot: expected {len(FOOT_VARIABLES)} values ({' '.join(FOOT_VARIABLE_NAMES)}), "
                         f"got {len(values)}")
    for name, v in zip(FOOT_VARIABLE_NAMES, values):
        check_number(f"foot: {name}", v, *FOOT_RANGES[name])
    ratio, toe_length, heel_ratio, ankle_ratio, stiffness = values
    if ankle_ratio >= heel_ratio:
        raise ValueError(f"foot: ankle_position_ratio = {ankle_ratio} must be below heel_ratio = {heel_ratio} "
                         "(the ankle sits on the heel plate)")
    n = len(base.toe_widths_m)
    big = ratio * base.width_m
    lesser = (base.width_m - big - (n - 1) * TOE_GAP_M) / (n - 1)
    length = toe_length / (1.0 - heel_ratio)
    heel = length - toe_length
    return replace(
        base, length_m=length, heel_length_m=heel, ankle_from_heel_back_m=ankle_ratio * length,
        toe_widths_m=(big,) + (lesser,) * (n - 1),
        big_toe_stiffness_nmm_per_deg=_PAPER.big_toe_stiffness_nmm_per_deg * stiffness,
        lesser_toe_stiffness_nmm_per_deg=_PAPER.lesser_toe_stiffness_nmm_per_deg * stiffness,
        heel_mass_kg=_PAPER.heel_mass_kg * heel / _PAPER.heel_length_m,
        toe_mass_kg=_PAPER.toe_mass_kg * toe_length / _PAPER.toe_length_m)


def foot_values(foot: FootParams) -> tuple[float, ...]:
    """The co-design values of a foot of the paper's structure (the inverse of `foot_params`)."""
    return (foot.toe_widths_m[0] / foot.width_m, foot.toe_length_m, foot.heel_length_m / foot.length_m,
            foot.ankle_from_heel_back_m / foot.length_m,
            foot.big_toe_stiffness_nmm_per_deg / _PAPER.big_toe_stiffness_nmm_per_deg)


def describe_foot(foot: FootParams) -> dict:
    """A foot in the units a reader checks (mm, N*mm/deg, g), JSON-ready: what best.json and export show."""
    return {"length_mm": foot.length_m * 1e3, "width_mm": foot.width_m * 1e3, "heel_length_mm": foot.heel_length_m * 1e3,
            "toe_length_mm": foot.toe_length_m * 1e3, "ankle_from_heel_back_mm": foot.ankle_from_heel_back_m * 1e3,
            "toe_widths_mm": [w * 1e3 for w in foot.toe_widths_m],
            "big_toe_stiffness_nmm_per_deg": foot.big_toe_stiffness_nmm_per_deg,
            "lesser_toe_stiffness_nmm_per_deg": foot.lesser_toe_stiffness_nmm_per_deg,
            "heel_mass_g": foot.heel_mass_kg * 1e3, "toe_mass_g": foot.toe_mass_kg * 1e3}
