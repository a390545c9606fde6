"""Coordinate frame ids (REP 103 / REP 105 style). See docs/architecture.md."""

WORLD = 'world'
"""Fixed ground frame of the hole field: x along the walk, z up, ground at z = 0."""

BASE_LINK = 'base_link'
"""Robot body: x forward, y left, z up, origin at the body centre."""

BASE_FOOTPRINT = 'base_footprint'
"""``base_link`` projected on the ground, x forward; the frame of ``holes``."""

CAMERA_OPTICAL = 'camera_optical_frame'
"""Camera optical frame: z out of the lens, x right, y down."""
