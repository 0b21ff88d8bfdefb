"""The documented default gait (deg, Eq. 10 order).

DEFAULT_GAIT was found by a short random search over sole-flat gaits (ankle pitch = knee - hip,
so the sole stays parallel to the pelvis) around the crouch pose: a slow, straight walk of
about 50 mm in 4.8 s that stays upright on both feet (see `gaitopt walk`).
"""

import numpy as np

#: a1 b1 c1 d1 (roll), a2 b2 c2 d2 (hip pitch), a3 b3 c3 d3 (knee), a4 b4 c4 d4 (ankle pitch), deg.
DEFAULT_GAIT = np.array([0.2, 1.6, 7.4, -0.9, 15.0, 5.9, -7.7, -1.1, 21.3, 6.8, -12.4, -1.6, 6.3, 0.9, -4.7, -0.5])
