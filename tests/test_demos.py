"""Tests of tea_cosim.demos: the Demonstration type, CSV and npz formats, folders, stiffness split."""

import doctest
import os
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tea_cosim.demos as demos_module
from tea_cosim.demos import (
    CSV_HEADER,
    SAMPLE_RATE_HZ,
    Demonstration,
    ImplausibleUnitWarning,
    load_folder,
    read_csv,
    read_npz,
    split_by_stiffness,
    write_csv,
    write_npz,
)
from tea_cosim.errors import InputError

FAST = settings(max_examples=30, deadline=None)


def make_demo(n=25, stiffness=320.5, metadata=None, seed=0):
    rng = np.random.default_rng(seed)
    z = np.linspace(0, 1, n)
    pos = np.c_[0.02 * z**2, 0.03 * z, 0.9 * z] + rng.normal(0, 1e-4, (n, 3))
    return Demonstration.from_positions(pos, stiffness, metadata if metadata is not None else
                                        {"operator": "A", "trial": 7, "leaf_age_days": 12.5})


def write_text(path, lines):
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


GOOD_LINES = [
    "# tea_cosim demonstration, format 1",
    "# stiffness_N_per_m: 320.5",
    "# operator: A",
    "time_s,y_m,z_m,theta_x_rad",
    "0.0,0.0,0.0,0.0",
    "0.1,0.0004,0.0011,0.021",
    "0.2,0.0009,0.0025,0.045",
]


def test_doctests_pass():
    result = doctest.testmod(demos_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 3


class TestDemonstration:
    def test_properties(self):
        d = make_demo(n=25)
        assert d.motion_time == 25
        assert d.duration == pytest.approx(2.4)
        assert d.positions.shape == (25, 3)
        np.testing.assert_array_equal(d.positions[:, 2], d.theta_x)
        assert SAMPLE_RATE_HZ == 10.0
        assert not d.time.flags.writeable
        with pytest.raises(AttributeError):
            d.stiffness = 3.0

    def test_equality(self):
        assert make_demo() == make_demo()
        assert make_demo() != make_demo(stiffness=100.0)
        assert make_demo() != make_demo(seed=1)

    def test_tolerates_tiny_time_jitter(self):
        t = np.arange(5) / 10.0 + np.array([0, 4e-7, -4e-7, 0, 9e-7])
        d = Demonstration(t, np.zeros(5), np.zeros(5), np.zeros(5), 100.0)
        assert d.motion_time == 5

    @pytest.mark.parametrize("change, match", [
        ({"y": np.zeros(4)}, r"Parameter `y`: expected 5 samples like `time`, got 4"),
        ({"time": [0.0], "y": [0.0], "z": [0.0], "theta_x": [0.0]}, r"Parameter `time`: need at least 2 samples"),
        ({"z": [0.0, np.nan, 0.0, 0.0, 0.0]}, r"Parameter `z`: values must be finite.*index \(1,\)"),
        ({"time": [0.0, 0.1, 0.2, 0.2, 0.3]}, r"Parameter `time`: time must be strictly increasing, but time\[3\]"),
        ({"time": [0.0, 0.1, 0.2, 0.35, 0.45]}, r"at 10 Hz .* the step from index 2 to 3 is 0.15 s"),
        ({"time": [0.0, 0.1, 0.2, 0.3, 0.40001]}, r"the step from index 3 to 4"),
        ({"stiffness": 0.0}, r"Parameter `stiffness`: must be finite and > 0, got 0.0"),
        ({"stiffness": -3.0}, r"Parameter `stiffness`: must be finite and > 0, got -3.0"),
        ({"stiffness": np.nan}, r"Parameter `stiffness`: must be finite and > 0"),
        ({"theta_x": np.zeros((5, 1))}, r"Parameter `theta_x`: expected a 1-D array"),
        ({"metadata": {"a:b": 1}}, r"Parameter `metadata`: key 'a:b'"),
        ({"metadata": {"stiffness_N_per_m": 1}}, r"reserved for the stiffness"),
        ({"metadata": {"ok": [1, 2]}}, r"Parameter `metadata`: value of 'ok' must be a str or a number"),
        ({"metadata": {"ok": True}}, r"value of 'ok' must be a str or a number"),
        ({"metadata": {"ok": "two\nlines"}}, r"must not contain line breaks"),
        ({"metadata": {"ok": float("inf")}}, r"value of 'ok' must be finite"),
        ({"metadata": "x"}, r"Parameter `metadata`: expected a dict"),
    ])
    def test_validation(self, change, match):
        args = {"time": np.arange(5) / 10.0, "y": np.zeros(5), "z": np.zeros(5), "theta_x": np.zeros(5),
                "stiffness": 100.0, "metadata": {}}
        args.update(change)
        with pytest.raises(InputError, match=match):
            Demonstration(**args)

    def test_from_positions(self):
        d = Demonstration.from_positions(np.ones((4, 3)), 50.0, start_time=1.5)
        np.testing.assert_allclose(d.time, [1.5, 1.6, 1.7, 1.8])
        with pytest.raises(InputError, match=r"Parameter `positions`: expected shape \(n, 3\)"):
            Demonstration.from_positions(np.ones((4, 2)), 50.0)


class TestCsv:
    def test_round_trip(self, tmp_path):
        d = make_demo()
        path = write_csv(d, tmp_path / "demo.csv")
        back = read_csv(path)
        assert back == d
        assert back.metadata == {"operator": "A", "trial": 7, "leaf_age_days": 12.5}
        assert isinstance(back.metadata["trial"], int)
        text = path.read_text()
        assert "# stiffness_N_per_m: 320.5\n" in text and ",".join(CSV_HEADER) + "\n" in text

    @FAST
    @given(data=st.lists(st.tuples(*[st.floats(-10, 10, allow_subnormal=False)] * 3), min_size=2, max_size=30),
           k=st.floats(1e-3, 1e5), start=st.floats(-100, 100))
    def test_round_trip_is_exact(self, tmp_path_factory, data, k, start):
        d = Demonstration.from_positions(np.array(data), k, {"note": "x"}, start_time=start)
        folder = tmp_path_factory.mktemp("rt")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ImplausibleUnitWarning)  # exactness is the point here, not units
            assert read_csv(write_csv(d, folder / "d.csv")) == d
        assert read_npz(write_npz(d, folder / "d.npz")) == d

    def test_atomic_write_leaves_no_temporary_file_and_overwrites(self, tmp_path):
        path = tmp_path / "demo.csv"
        write_csv(make_demo(stiffness=1.0), path)
        write_csv(make_demo(stiffness=2.0), path)
        assert read_csv(path).stiffness == 2.0
        assert sorted(os.listdir(tmp_path)) == ["demo.csv"]

    def test_failed_write_keeps_the_old_file(self, tmp_path, monkeypatch):
        path = tmp_path / "demo.csv"
        write_csv(make_demo(stiffness=1.0), path)

        def broken_replace(src, dst):
            raise OSError("disk full")

        monkeypatch.setattr(demos_module.os, "replace", broken_replace)
        with pytest.raises(OSError, match="disk full"):
            write_csv(make_demo(stiffness=2.0), path)
        monkeypatch.undo()
        assert read_csv(path).stiffness == 1.0
        assert sorted(os.listdir(tmp_path)) == ["demo.csv"]

    def test_write_errors(self, tmp_path):
        with pytest.raises(InputError, match=r"Parameter `path`: folder .* does not exist"):
            write_csv(make_demo(), tmp_path / "missing" / "demo.csv")
        with pytest.raises(InputError, match=r"Parameter `demo`: expected a Demonstration"):
            write_csv({"time": []}, tmp_path / "demo.csv")

    def test_reads_the_documented_example(self, tmp_path):
        d = read_csv(write_text(tmp_path / "ex.csv", GOOD_LINES))
        assert d.stiffness == 320.5 and d.metadata == {"operator": "A"} and d.motion_time == 3

    @pytest.mark.parametrize("edit, match", [
        (lambda L: L[:1] + L[2:], r"ex.csv': missing the '# stiffness_N_per_m: <value>' line"),
        (lambda L: L[:1] + ["# stiffness_N_per_m: soft"] + L[2:], r"line 2: stiffness_N_per_m must be a finite number > 0"),
        (lambda L: L[:1] + ["# stiffness_N_per_m: -4"] + L[2:], r"line 2: stiffness_N_per_m must be"),
        (lambda L: L[:1] + ["# stiffness_N_per_m: nan"] + L[2:], r"line 2: stiffness_N_per_m must be"),
        (lambda L: L[:3] + ["time_s,y_mm,z_m,theta_x_rad"] + L[4:], r"line 4: expected the header 'time_s,y_m,z_m,theta_x_rad' \(columns and units\)"),
        (lambda L: L[:3] + ["time,y,z,theta"] + L[4:], r"line 4: expected the header"),
        (lambda L: L[:3], r"missing the header row"),
        (lambda L: L[:5], r"need at least 2 data rows, got 1"),
        (lambda L: L[:5] + ["0.1,0.0004,abc,0.021"] + L[6:], r"ex.csv', line 6: not a number in '0.1,0.0004,abc,0.021'"),
        (lambda L: L[:5] + ["0.1,0.0004,nan,0.021"] + L[6:], r"line 6: values must be finite"),
        (lambda L: L[:5] + ["0.1,0.0004,0.021"] + L[6:], r"line 6: expected 4 values, got 3"),
        (lambda L: L[:6] + ["0.25,0.0009,0.0025,0.045"], r"line 7: time must be sampled at 10 Hz"),
        (lambda L: L[:6] + ["0.1,0.0009,0.0025,0.045"], r"line 7: time must be strictly increasing"),
        (lambda L: L[:5] + ["# late comment"] + L[5:], r"line 6: comment after the header row"),
        (lambda L: L[:2] + ["# bad#key: 1"] + L[3:], r"ex.csv': Parameter `metadata`: key 'bad#key'"),
    ])
    def test_malformed(self, tmp_path, edit, match):
        path = write_text(tmp_path / "ex.csv", edit(list(GOOD_LINES)))
        with pytest.raises(InputError, match=match):
            read_csv(path)

    def test_blank_lines_and_free_comments_are_ignored(self, tmp_path):
        lines = GOOD_LINES[:3] + ["", "# recorded in the lab"] + GOOD_LINES[3:5] + [""] + GOOD_LINES[5:]
        assert read_csv(write_text(tmp_path / "ex.csv", lines)).motion_time == 3

    def test_missing_or_unreadable_file(self, tmp_path):
        with pytest.raises(InputError, match=r"Parameter `path`: file .*nope.csv' does not exist"):
            read_csv(tmp_path / "nope.csv")
        bad = tmp_path / "bad.csv"
        bad.write_bytes(b"\xff\xfe\x00garbage")
        with pytest.raises(InputError, match=r"Parameter `path`: cannot read"):
            read_csv(bad)


class TestNpz:
    def test_round_trip_keeps_metadata_types(self, tmp_path):
        d = make_demo(metadata={"trial": 3, "note": "12", "weight": 1.5})
        back = read_npz(write_npz(d, tmp_path / "demo.npz"))
        assert back == d and back.metadata["note"] == "12"
        assert sorted(os.listdir(tmp_path)) == ["demo.npz"]

    def test_corrupt_and_incomplete_files(self, tmp_path):
        junk = tmp_path / "junk.npz"
        junk.write_text("not a zip")
        with pytest.raises(InputError, match=r"junk.npz' is not a readable .npz archive"):
            read_npz(junk)
        partial = tmp_path / "partial.npz"
        np.savez(partial, time=np.arange(3) / 10.0)
        with pytest.raises(InputError, match=r"partial.npz': missing array\(s\) \['format_version'"):
            read_npz(partial)
        d = make_demo()
        wrong = tmp_path / "wrong.npz"
        np.savez(wrong, format_version=np.array(2), time=d.time, y=d.y, z=d.z, theta_x=d.theta_x,
                 stiffness=np.array(1.0), metadata_json=np.array("{}"))
        with pytest.raises(InputError, match=r"unsupported format_version"):
            read_npz(wrong)
        bad = tmp_path / "bad.npz"
        np.savez(bad, format_version=np.array(1), time=d.time * 2, y=d.y, z=d.z, theta_x=d.theta_x,
                 stiffness=np.array(1.0), metadata_json=np.array("{}"))
        with pytest.raises(InputError, match=r"bad.npz': Parameter `time`: time must be sampled at 10 Hz"):
            read_npz(bad)
        with pytest.raises(InputError, match=r"does not exist"):
            read_npz(tmp_path / "nope.npz")


class TestFolder:
    def test_loads_csv_files_in_name_order(self, tmp_path):
        for name, k in [("b.csv", 2.0), ("a.csv", 1.0), ("c.csv", 3.0)]:
            write_csv(make_demo(stiffness=k), tmp_path / name)
        write_npz(make_demo(stiffness=9.0), tmp_path / "z.npz")
        (tmp_path / "notes.txt").write_text("ignored")
        assert [d.stiffness for d in load_folder(tmp_path)] == [1.0, 2.0, 3.0]

    def test_errors(self, tmp_path):
        with pytest.raises(InputError, match=r"Parameter `directory`: no \*.csv demonstration in"):
            load_folder(tmp_path)
        with pytest.raises(InputError, match=r"Parameter `directory`: .* is not a folder"):
            load_folder(tmp_path / "missing")
        write_text(tmp_path / "broken.csv", GOOD_LINES[:1] + GOOD_LINES[2:])
        with pytest.raises(InputError, match=r"broken.csv': missing the '# stiffness_N_per_m"):
            load_folder(tmp_path)


class TestSplit:
    def test_split(self):
        ds = [make_demo(stiffness=k) for k in (50.0, 900.0, 300.0, 60.0)]
        low, high = split_by_stiffness(ds, 300.0)
        assert [d.stiffness for d in low] == [50.0, 60.0]
        assert [d.stiffness for d in high] == [900.0, 300.0]
        assert split_by_stiffness(ds, 1e4) == (ds, [])

    def test_errors(self):
        with pytest.raises(InputError, match=r"Parameter `threshold`: must be finite and > 0"):
            split_by_stiffness([make_demo()], 0.0)
        with pytest.raises(InputError, match=r"Parameter `demos`: item 1 is a dict"):
            split_by_stiffness([make_demo(), {}], 10.0)
