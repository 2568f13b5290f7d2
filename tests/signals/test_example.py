"""pedsafe.signals.example: the bundled synthetic record and its generator."""

from __future__ import annotations

import numpy as np

from pedsafe.cli.criteria import example_path as cli_example_path
from pedsafe.signals import example
from pedsafe.signals.readers import read_csv
from pedsafe.signals.vocabulary import CHANNELS


def test_the_record_has_every_vocabulary_channel_in_si():
    t, chans = example.build_channels()
    assert list(chans) == list(CHANNELS)
    assert all(unit == CHANNELS[name].unit for name, (unit, _) in chans.items())
    assert t[0] == 0.0 and t[-1] == example.END_TIME_S and np.allclose(np.diff(t), 1.0 / example.SAMPLE_RATE_HZ)


def test_the_bundled_file_is_the_record_the_cli_reads():
    assert example.example_path() == cli_example_path()
    read = read_csv(example.example_path())
    _, chans = example.build_channels()
    # 6 significant digits in the file; the reader converts g, deg and mm back to SI
    for name in ("head_acc_x", "knee_varus_angle_left", "thorax_depth_ap", "femur_moment_mid_left_x"):
        np.testing.assert_allclose(read[name].values, chans[name][1], rtol=1e-5, atol=1e-9 * np.abs(chans[name][1]).max())


def test_another_seed_changes_only_the_noisy_channels():
    _, a = example.build_channels()
    _, b = example.build_channels(seed=1)
    assert not np.array_equal(a["head_acc_x"][1], b["head_acc_x"][1])
    np.testing.assert_array_equal(a["head_angvel_y"][1], b["head_angvel_y"][1])  # noise-free
