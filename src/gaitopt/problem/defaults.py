"""The documented default gait and the default bounds of the 16 design variables (Eq. 10), deg.

DEFAULT_GAIT was found by a short random search over sole-flat gaits (ankle pitch = knee - hip,
so the sole stays parallel to the pelvis) around the crouch pose: a slow, straight walk of
about 50 mm in 4.8 s that stays upright on both feet (see `gaitopt walk`).

Bounds (the paper gives none) are centred on the crouch pose (roll 1.5, hip 15, knee 30,
ankle 15 deg) and sized from the joint ranges and the robot's size:
- roll (a1 b1 c1 d1): offset +-2 deg (a constant lean), sway amplitude up to 8 deg: at the hip
  height of 234 mm, 8 deg moves the pelvis about 33 mm sideways, beyond the 22 mm from the
  leg line to the inner edge of the sole; the second harmonic +-2 deg;
- hip pitch (a2..d2): offset 5..25 deg (upright to deep crouch), swing +-12 deg (a 27 mm step
  half-amplitude for a 130 mm leg), second harmonic +-5 deg;
- knee pitch (a3..d3): offset 15..45 deg (the crouch 30 deg +-15), swing +-15 deg for foot
  clearance, second harmonic +-8 deg (a lift once per step);
- ankle pitch (a4..d4): offset 0..25 deg (flat sole needs knee - hip, 15 deg in the crouch),
  swing +-12 deg, second harmonic +-5 deg.
All lie well inside the joint ranges (knee -5..140, hip -90..110, ankle -90..90, rolls +-45 deg).
"""

import numpy as np

#: a1 b1 c1 d1 (roll), a2 b2 c2 d2 (hip pitch), a3 b3 c3 d3 (knee), a4 b4 c4 d4 (ankle pitch), deg.
DEFAULT_GAIT = np.array([0.2, 1.6, 7.4, -0.9, 15.0, 5.9, -7.7, -1.1, 21.3, 6.8, -12.4, -1.6, 6.3, 0.9, -4.7, -0.5])

#: (16, 2) low/high per design variable, deg, in Eq. 10 order.
DEFAULT_BOUNDS = np.array(
    [
        [-2.0, 2.0], [-8.0, 8.0], [-8.0, 8.0], [-2.0, 2.0],
        [5.0, 25.0], [-12.0, 12.0], [-12.0, 12.0], [-5.0, 5.0],
        [15.0, 45.0], [-15.0, 15.0], [-15.0, 15.0], [-8.0, 8.0],
        [0.0, 25.0], [-12.0, 12.0], [-12.0, 12.0], [-5.0, 5.0],
    ]
)
