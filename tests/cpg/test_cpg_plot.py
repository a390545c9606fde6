"""python -m hexfft_cpg.plot writes the three PNGs."""

import matplotlib.image

from hexfft_cpg import plot


def test_plot_writes_pngs(tmp_path):
    assert plot.main(['--out', str(tmp_path), '--cycles', '1']) == 0
    for name in ('cpg_limit_cycle.png', 'cpg_joint_trajectories.png', 'cpg_foot_paths.png'):
        image = matplotlib.image.imread(tmp_path / name)
        assert image.shape[0] > 300 and image.shape[1] > 500
        assert image[..., :3].std() > 0.05  # not a blank canvas


def test_plot_refuses_infeasible_step_length(tmp_path, capsys):
    assert plot.main(['--out', str(tmp_path), '--step-length', '0.5']) == 2
    assert 'feasible range' in capsys.readouterr().err
