"""The gait controller's states, pose kinds and tripods (names shared by its parts)."""

import math

from hexfft_interfaces import GaitState

STANDING = GaitState.STANDING.value
WALKING = GaitState.WALKING.value
TO_PHOTOGRAPH = GaitState.TO_PHOTOGRAPH.value
PHOTOGRAPH = GaitState.PHOTOGRAPH.value
FROM_PHOTOGRAPH = GaitState.FROM_PHOTOGRAPH.value
STOPPED = GaitState.STOPPED.value

READY = 'ready'
"""Pose kind: the ready posture (all feet mid-stroke, zero offsets)."""
PAUSED = 'paused'
"""Pose kind: frozen at the canonical handover."""
MOVING = 'moving'
"""Pose kind: neither (walking, stepping in or out, stopped on the way)."""

HANDOVER_PHASE = math.pi  # lf touchdown: tripod A at the front, tripod B at the back
TRIPOD_A = (0, 3, 4)
TRIPOD_B = (1, 2, 5)
