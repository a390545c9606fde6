"""Run the perception pipeline again on a recording: ``python -m hexfft_perception.replay DIR``.

``DIR`` is a rosbag2 recording of ``python -m hexfft_bringup.run --record DIR`` (or of any
graph whose perception node was recorded): the camera frames, ``holes`` (stamped with the source
frame's time) and ``hole_period``, with the calibration and the perception node's parameters
beside it (``DIR/calibration.yaml``, ``DIR/perception_parameters.yaml``; or given here). Each
published estimate is paired with its source frame through the ``holes`` stamp; the frame goes
through the same :class:`~hexfft_perception.pipeline.HolePipeline` offline, and the replayed
period is printed beside the recorded one. Exit status 0 when every estimate with a recorded
frame is reproduced within ``--tolerance-mm`` (0.01 mm), 1 otherwise, 2 for bad input.

Reads the recording with ``rosbags`` (no ROS graph, no rclpy)::

    python -m hexfft_perception.replay out/demo_bag --plot out/replay.png
"""

import argparse
import dataclasses
import pathlib
import sys

import cv2
import numpy as np
import yaml

from hexfft_interfaces import topics
from hexfft_interfaces.image import image_to_numpy

from .birdseye import CalibrationError, load_calibration
from .pipeline import HolePipeline, PinholeScale, PipelineConfig
from .segmentation import SegmentationConfig

_TO_BGR = {'bgr8': None, '8UC3': None, 'rgb8': cv2.COLOR_RGB2BGR,
           'bgra8': cv2.COLOR_BGRA2BGR, 'rgba8': cv2.COLOR_RGBA2BGR}


@dataclasses.dataclass
class ReplayRow:
    """One recorded estimate and its replay.

    Attributes
    ----------
    stamp_s : float
        Source frame time (s, the recording's clock).
    recorded_m : float
        The recorded ``hole_period`` (m).
    replayed_m : float
        The pipeline's period on the recorded frame (m); NaN without the frame or estimate.
    confidence : float
        The replay's confidence (0..1; NaN without the frame).
    note : str
        Why there is no replayed value, if there is none.
    """

    stamp_s: float
    recorded_m: float
    replayed_m: float
    confidence: float
    note: str = ''

    @property
    def difference_mm(self):
        """replayed - recorded (mm); NaN when not replayed."""
        return (self.replayed_m - self.recorded_m) * 1e3


def pipeline_from_parameters(calibration, parameters):
    """The perception node's pipeline from its ``ros__parameters`` (missing ones: defaults).

    Parameters
    ----------
    calibration : hexfft_perception.birdseye.Calibration
    parameters : dict
        ``hsv_lower``, ``hsv_upper``, ``method``, ``metric``, ``focal_px``,
        ``pinhole_distance_m``, as perception_node declares them.

    Returns
    -------
    HolePipeline
    """
    segmentation = SegmentationConfig() if 'hsv_lower' not in parameters else \
        SegmentationConfig(hsv_lower=tuple(parameters['hsv_lower']),
                           hsv_upper=tuple(parameters['hsv_upper']))
    pinhole = None
    if parameters.get('metric', 'calibration') == 'pinhole':
        pinhole = PinholeScale(float(parameters['focal_px']),
                               float(parameters['pinhole_distance_m']))
    return HolePipeline(calibration, PipelineConfig(
        segmentation=segmentation, method=parameters.get('method', 'centres'),
        pinhole=pinhole))


def _stamp_ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def read_recording(path):
    """Camera frames by stamp, ``holes`` stamps and ``hole_period`` values, in recorded order.

    Returns
    -------
    frames : dict of int -> message
        Camera frames by header stamp (ns).
    hole_stamps : list of int
        Header stamps (ns) of the ``holes`` messages, in order.
    periods : list of float
        ``hole_period`` values (m), in order.
    """
    from rosbags.highlevel import AnyReader

    wanted = {topics.CAMERA_IMAGE.name: 'frame', topics.HOLES.name: 'holes',
              topics.HOLE_PERIOD.name: 'period'}
    frames, hole_stamps, periods = {}, [], []
    with AnyReader([pathlib.Path(path)]) as reader:
        # Topic names are fully qualified (a namespace in front): match on the tail.
        kinds = {}
        for conn in reader.connections:
            for name, kind in wanted.items():
                if conn.topic == '/' + name or conn.topic.endswith('/' + name):
                    kinds[conn.id] = kind
        connections = [c for c in reader.connections if c.id in kinds]
        for conn, _t, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, conn.msgtype)
            kind = kinds[conn.id]
            if kind == 'frame':
                frames[_stamp_ns(msg.header.stamp)] = msg
            elif kind == 'holes':
                hole_stamps.append(_stamp_ns(msg.header.stamp))
            else:
                periods.append(float(msg.data))
    return frames, hole_stamps, periods


def replay(path, calibration_file=None, parameters_file=None):
    """Replay every recorded estimate (see the module docstring).

    Returns
    -------
    list of ReplayRow

    Raises
    ------
    ValueError
        For a recording without the calibration or with ``holes`` and ``hole_period`` counts
        that cannot be paired.
    """
    path = pathlib.Path(path)
    calibration_file = calibration_file or path / 'calibration.yaml'
    parameters_file = parameters_file or path / 'perception_parameters.yaml'
    try:
        calibration = load_calibration(calibration_file)
    except CalibrationError as exc:
        raise ValueError(f'{exc} (give --calibration FILE for a recording without one)') \
            from None
    parameters = {}
    if pathlib.Path(parameters_file).is_file():
        loaded = yaml.safe_load(pathlib.Path(parameters_file).read_text()) or {}
        parameters = next(iter(loaded.values()), {}).get('ros__parameters', {})
    pipeline = pipeline_from_parameters(calibration, parameters)
    frames, hole_stamps, periods = read_recording(path)
    if len(hole_stamps) != len(periods):
        raise ValueError(f'{len(hole_stamps)} holes but {len(periods)} hole_period messages: '
                         f'cannot pair estimates with their frames')
    rows = []
    for stamp, recorded in zip(hole_stamps, periods, strict=True):
        row = ReplayRow(stamp * 1e-9, recorded, float('nan'), float('nan'))
        msg = frames.get(stamp)
        if msg is None:
            row.note = 'frame not recorded'
        elif msg.encoding not in _TO_BGR:
            row.note = f'encoding {msg.encoding}'
        else:
            image = np.ascontiguousarray(image_to_numpy(msg))
            if _TO_BGR[msg.encoding] is not None:
                image = cv2.cvtColor(image, _TO_BGR[msg.encoding])
            result = pipeline.process(image)
            row.confidence = float(result.confidence)
            if result.ok:
                row.replayed_m = float(result.period_m)
            else:
                row.note = result.reason
        rows.append(row)
    return rows


def plot_replay(path, rows, title=''):
    """Recorded and replayed periods against time (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = np.array([r.stamp_s for r in rows])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True,
                                      gridspec_kw={'height_ratios': (3, 1)})
    top.plot(t, [r.recorded_m * 100 for r in rows], 'o', mfc='none', label='recorded')
    top.plot(t, [r.replayed_m * 100 for r in rows], 'x', label='replayed')
    top.set_ylabel('hole period (cm)')
    top.legend(fontsize=8)
    top.set_title(title or 'hole_period: recorded and replayed')
    bottom.plot(t, [r.difference_mm for r in rows], '.', color='k')
    bottom.set_ylabel('difference (mm)')
    bottom.set_xlabel('source frame time (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog='python -m hexfft_perception.replay',
        description='Run the perception pipeline on the camera frames of a recording and '
                    'print its estimates beside the recorded hole_period.')
    parser.add_argument('recording', help='rosbag2 directory (python -m hexfft_bringup.run '
                                          '--record DIR)')
    parser.add_argument('--calibration', help='calibration YAML (default: DIR/calibration.yaml)')
    parser.add_argument('--params', help="perception_node's ros__parameters YAML (default: "
                                          'DIR/perception_parameters.yaml)')
    parser.add_argument('--tolerance-mm', type=float, default=0.01,
                        help='largest accepted |replayed - recorded| (mm, default 0.01)')
    parser.add_argument('--plot', metavar='FILE.png', help='draw recorded and replayed periods')
    args = parser.parse_args(argv)
    try:
        rows = replay(args.recording, args.calibration, args.params)
    except (ValueError, OSError) as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 2
    print(f'{"frame t (s)":>11}  {"recorded (mm)":>13}  {"replayed (mm)":>13}  '
          f'{"diff (mm)":>9}  confidence')
    for r in rows:
        print(f'{r.stamp_s:11.3f}  {r.recorded_m * 1e3:13.4f}  {r.replayed_m * 1e3:13.4f}  '
              f'{r.difference_mm:9.5f}  {r.confidence:10.3f}  {r.note}')
    diffs = np.array([abs(r.difference_mm) for r in rows if np.isfinite(r.difference_mm)])
    worst = float(diffs.max()) if diffs.size else float('nan')
    print(f'replay: {diffs.size} of {len(rows)} recorded estimates replayed, largest '
          f'difference {worst:.6f} mm (tolerance {args.tolerance_mm:g} mm)')
    if args.plot:
        plot_replay(args.plot, rows, title=f'{args.recording}: largest difference '
                                           f'{worst:.4f} mm')
    return 0 if rows and diffs.size == len(rows) and worst <= args.tolerance_mm else 1


if __name__ == '__main__':
    sys.exit(main())
