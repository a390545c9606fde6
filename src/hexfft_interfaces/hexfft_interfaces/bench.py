"""Benchmark: 640x480 rgb8 Image -> numpy -> Image round trip (target < 1 ms median).

Run ``python -m hexfft_interfaces.bench [--repeats N] [--width W --height H]``. Prints the median
and p95 of the round trip through :mod:`hexfft_interfaces.image` beside a naive baseline measured
in the same run (``msg.data = array.tolist()`` and ``np.array(msg.data)``, the usual cv_bridge-free
code), and the ratio between them.
"""

import argparse
import time

import numpy as np
from sensor_msgs.msg import Image

from .image import image_to_numpy, numpy_to_image


def _time_it(function, repeats):
    samples = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        function()
        samples[i] = time.perf_counter() - start
    return samples


def _naive_round_trip(image):
    msg = Image(height=image.shape[0], width=image.shape[1], encoding='rgb8',
                step=image.shape[1] * 3)
    msg.data = image.ravel().tolist()
    return np.array(msg.data, dtype=np.uint8).reshape(image.shape)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=300)
    parser.add_argument('--baseline-repeats', type=int, default=10)
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    args = parser.parse_args(argv)
    image = np.random.default_rng(0).integers(0, 256, (args.height, args.width, 3), np.uint8)
    msg_view = {}

    def round_trip():
        msg = numpy_to_image(image, 'rgb8')
        msg_view['out'] = numpy_to_image(image_to_numpy(msg), 'rgb8')

    round_trip()
    assert np.array_equal(image_to_numpy(msg_view['out']), image)
    ours = _time_it(round_trip, args.repeats)
    to_numpy_msg = numpy_to_image(image, 'rgb8')
    view_only = _time_it(lambda: image_to_numpy(to_numpy_msg), args.repeats)
    naive = _time_it(lambda: _naive_round_trip(image), args.baseline_repeats)
    size = f'{args.width}x{args.height} rgb8'
    print(f'{size} Image -> numpy -> Image round trip ({args.repeats} runs)')
    print(f'  hexfft_interfaces.image: median {np.median(ours) * 1e3:.3f} ms, '
          f'p95 {np.percentile(ours, 95) * 1e3:.3f} ms  (target < 1 ms median)')
    print(f'  Image -> numpy view alone: median {np.median(view_only) * 1e6:.1f} us (zero copy)')
    print(f'  naive tolist()/np.array baseline ({args.baseline_repeats} runs): median '
          f'{np.median(naive) * 1e3:.1f} ms')
    print(f'  speed-up over the baseline: {np.median(naive) / np.median(ours):.0f}x')


if __name__ == '__main__':
    main()
