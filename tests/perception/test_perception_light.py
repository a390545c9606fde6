"""Light: brightness 0.5x-1.5x, a shadow band, a white-balance shift. Every frame gives the
period within 1 mm, or a clear refusal (no estimate, or confidence below the node's 0.5)."""

import dataclasses
import math

import numpy as np
import pytest

from hexfft_perception import camera, render, scenes
from hexfft_perception.pipeline import HolePipeline

MIN_CONFIDENCE = 0.5  # perception_node's default min_confidence
SEEDS = range(6)


@pytest.fixture(scope='module')
def pipeline():
    return HolePipeline(scenes.calibrate_in_the_loop())


LIGHT = {
    'half as bright': dict(brightness=0.5),
    '0.75x': dict(brightness=0.75),
    '1.25x': dict(brightness=1.25),
    '1.5x, clipped': dict(brightness=1.5),
    'shadow across the holes': dict(shadow_band=(0.0, 40.0, 120.0, 0.55)),
    'shadow along a hole': dict(shadow_band=(math.pi / 2, 30.0, 70.0, 0.55)),
    'slanted shadow, dim': dict(shadow_band=(0.4, -20.0, 90.0, 0.5), brightness=0.7),
    'warm cast': dict(white_balance_bgr=(0.8, 1.0, 1.2)),
    'cool cast': dict(white_balance_bgr=(1.2, 1.0, 0.8)),
}


@pytest.mark.parametrize('name', list(LIGHT))
def test_light_changes_give_the_period_within_1mm_or_a_refusal(pipeline, name):
    effects = dataclasses.replace(scenes.HARD_EFFECTS, **LIGHT[name])
    measured, refused = [], []
    for seed in SEEDS:
        rng = np.random.default_rng(900 + seed)
        hole_scene = scenes.random_hole_scene(rng)
        image = render.render(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(),
                              hole_scene.scene, effects, rng=rng)
        result = pipeline.process(image)
        if not result.ok or result.confidence < MIN_CONFIDENCE:
            refused.append(seed)
            continue
        error_mm = abs(result.period_m - hole_scene.field.period) * 1e3
        assert error_mm < 1.0, f'{name}, seed {seed}: {error_mm:.2f} mm at confidence ' \
                               f'{result.confidence:.2f}'
        measured.append(error_mm)
    # Refusing is allowed, but not as the rule: most frames still give the period.
    assert len(measured) >= 4, f'{name}: refused seeds {refused}'


def test_light_effects_change_the_image_as_described():
    scene = render.Scene()
    base = render.render_optical(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(), scene)
    bright = render.render_optical(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(), scene,
                                   render.Effects(brightness=1.5,
                                                  white_balance_bgr=(1.0, 1.0, 0.5)))
    np.testing.assert_allclose(bright[..., 0], 1.5 * base[..., 0], rtol=1e-6)
    np.testing.assert_allclose(bright[..., 2], 0.75 * base[..., 2], rtol=1e-6)
    shaded = render.render_optical(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(), scene,
                                   render.Effects(shadow_band=(0.0, 0.0, 100.0, 0.5)))
    ratio = shaded[240, :, 1] / base[240, :, 1]
    assert ratio[319] == pytest.approx(0.5) and ratio[0] == pytest.approx(1.0)
    for bad in (dict(brightness=0), dict(white_balance_bgr=(1, 1)),
                dict(shadow_band=(0, 0, 10, 1.0))):
        with pytest.raises(ValueError):
            render.Effects(**bad)
