"""The benchmark runs and measures both estimators on the same frames (no timing asserts)."""

from hexfft_perception import bench


def test_bench_size_reports_stages_and_the_paper_baseline():
    report = bench.bench_size(640, 480, n_frames=4, n_scenes=4)
    assert set(report['stages_ms']) == {'warp', 'segment', 'profile', 'period', 'total'}
    assert all(p50 > 0 and p95 >= p50 for p50, p95 in report['stages_ms'].values())
    assert report['time_ratio_ours_to_paper_p50'] > 0
    # Same frames: the paper's bin argmax is far off, ours is sub-millimetre.
    assert report['error_mm_ours']['max'] < 1.0
    assert report['error_mm_paper']['median'] > 5 * report['error_mm_ours']['median']
