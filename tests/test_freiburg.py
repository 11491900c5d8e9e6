"""load_freiburg, load_mit_csail and the range matcher (issue 13, item 3)."""

import gzip
from importlib.resources import files

import numpy as np
import pandas as pd
import pytest

from seq2seq_pose import DataWarning, ReaderError, metrics
from seq2seq_pose.datasets import load_freiburg, load_mit_csail
from seq2seq_pose.io import match_scans, read_carmen

MIT = files("seq2seq_pose.datasets") / "data" / "mit_csail"
CORRECTED = MIT / "csail-corrected.log.gz"


@pytest.fixture(scope="module")
def csail():
    return load_mit_csail()


def test_mit_csail_every_corrected_line_matches_a_scan(csail):
    assert (csail.n_matched, csail.n_corrected) == (406, 406)
    rec = csail.recording
    assert {k: f.shape for k, f in rec.items()} == {
        "odom": (1988, 10),
        "scan": (1988, 362),
        "ground_truth": (1988, 4),
    }
    np.testing.assert_array_equal(rec["ground_truth"]["stamp"], rec["scan"]["stamp"])
    assert csail.anchors.shape == (406, 4)
    assert csail.relations.shape == (1172, 5)
    assert "Kümmerle" in csail.DESCR


def test_mit_csail_ground_truth_scores_centimetres_on_the_relations(csail):
    truth = csail.recording["ground_truth"]
    err = metrics.relation_error(truth["stamp"], truth, csail.relations)
    assert err.count == 1172
    assert err.trans_mean < 0.06  # raw odometry: 1.681 m
    assert np.degrees(err.rot_mean) < 3.0


def test_a_corrected_log_whose_stamps_are_unusable_keeps_every_line():
    with pytest.warns(DataWarning, match="file order"):
        log = read_carmen(CORRECTED, laser_poses=True)
    assert log["scan"].shape == (406, 362) and log["scan_pose"].shape == (406, 4)
    assert log["scan"].attrs["stamps"] == "file order"
    assert np.all(np.diff(log["scan"]["stamp"]) > 0)


def test_usable_stamps_are_still_de_duplicated(tmp_path):
    lines = [
        f"FLASER 2 1.0 {r} 0 0 0 0 0 0 {t} host {t}"
        for r, t in [(1.0, 10.0), (1.1, 10.1), (1.2, 10.1), (1.3, 10.2), (1.4, 10.3)]
    ]
    (tmp_path / "run.log").write_text("\n".join(lines))
    with pytest.warns(DataWarning, match="1 duplicated stamp"):
        scan = read_carmen(tmp_path / "run.log")["scan"]
    assert scan["stamp"].tolist() == [10.0, 10.1, 10.2, 10.3]


def test_matching_by_ranges_survives_a_shifted_varying_clock(csail):
    scan = csail.recording["scan"]
    rows = np.arange(3, len(scan), 7)
    lines = scan.iloc[rows].copy()
    # another clock: starts near 0, drifts, and is printed with 6 digits
    lines["stamp"] = np.round((lines["stamp"] - 1.13486e9) * 1.001 + 0.3, 2)
    lines.iloc[:, 1:] = np.round(lines.iloc[:, 1:].to_numpy(), 2)
    match = match_scans(scan, lines)
    assert match.n_matched == match.n_corrected == len(rows)
    np.testing.assert_array_equal(match.rows, rows)
    assert match.max_gap <= 0.005 + 1e-6


def test_matching_reports_lines_without_a_scan(csail):
    scan = csail.recording["scan"]
    lines = scan.iloc[[10, 20, 30], 1:].to_numpy().copy()
    lines[1] += 0.5
    match = match_scans(scan, lines)
    assert match.rows.tolist() == [10, -1, 30]
    assert (match.n_matched, match.n_corrected) == (2, 3)
    with pytest.raises(ValueError, match="360 beams and the scans 361"):
        match_scans(scan, lines[:, :-1])


def test_load_freiburg_from_the_carmen_log():
    data = load_freiburg(MIT / "mit-csail.clf.gz", CORRECTED)
    assert data.n_matched == 406 and data.relations is None
    assert data.recording["ground_truth"].shape == (1988, 4)


def test_load_freiburg_without_corrected_log():
    data = load_freiburg(MIT / "mit-csail.clf.gz")
    assert "ground_truth" not in data.recording
    assert data.anchors is None and data.n_matched == 0


def test_a_corrected_log_of_another_run_is_one_clear_error(tmp_path):
    other = tmp_path / "other-corrected.log.gz"
    line = "FLASER 361 " + " ".join(["3.25"] * 361) + " 0 0 0 0 0 0 5.0 host 5.0\n"
    other.write_bytes(gzip.compress(line.encode() * 3))
    with pytest.raises(ReaderError, match="other-corrected.log.gz: none of its 3"):
        load_freiburg(MIT / "mit-csail.orig.bag", other)


def test_load_freiburg_names_a_missing_file(tmp_path):
    with pytest.raises(ReaderError, match="nope.bag"):
        load_freiburg(tmp_path / "nope.bag")
    with pytest.raises(ReaderError, match="nope.log"):
        load_freiburg(MIT / "mit-csail.clf.gz", tmp_path / "nope.log")


def test_anchors_sit_on_scan_stamps(csail):
    scan = csail.recording["scan"].set_index("stamp")
    assert csail.anchors["stamp"].isin(scan.index).all()
    assert isinstance(csail.anchors, pd.DataFrame)
