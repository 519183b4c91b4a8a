"""identify.log: CSV and .npz motion logs, their errors, and q̇/q̈ by filtering."""

from __future__ import annotations

import numpy as np
import pytest

from armdyn.identify.errors import LogError
from armdyn.identify.log import csv_text, read_log, samples

JOINTS = ("shoulder", "elbow")


def _signals(N: int = 3000, fs: float = 1000.0):
    t = np.arange(N) / fs
    w = 2 * np.pi * np.array([0.5, 1.5])
    q = 0.3 * np.sin(np.outer(t, w))
    dq = 0.3 * w * np.cos(np.outer(t, w))
    ddq = -0.3 * w**2 * np.sin(np.outer(t, w))
    tau = 2.0 * q + 0.1
    return t, q, dq, ddq, tau


def test_csv_round_trip_is_exact(tmp_path):
    t, q, dq, ddq, tau = _signals(50)
    path = tmp_path / "log.csv"
    path.write_text(csv_text(JOINTS, t, q=q, tau=tau, dq=dq, ddq=ddq))
    log = read_log(path, JOINTS)
    for got, ref in ((log.t, t), (log.q, q), (log.tau, tau), (log.dq, dq), (log.ddq, ddq)):
        np.testing.assert_array_equal(got, ref)


def test_csv_columns_in_any_order_and_extras_ignored(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text(
        "tau_elbow,temperature,q_elbow,t,q_shoulder,tau_shoulder\n4,20,3,0.0,1,2\n8,21,7,0.1,5,6\n"
    )
    log = read_log(path, JOINTS)
    np.testing.assert_array_equal(log.q, [[1, 3], [5, 7]])
    np.testing.assert_array_equal(log.tau, [[2, 4], [6, 8]])
    np.testing.assert_array_equal(log.t, [0.0, 0.1])
    assert log.dq is None and log.ddq is None


def test_npz_log(tmp_path):
    t, q, dq, ddq, tau = _signals(40)
    path = tmp_path / "log.npz"
    np.savez(path, t=t, q=q, tau=tau, dq=dq, ddq=ddq, joint_names=np.array(JOINTS))
    log = read_log(path, JOINTS)
    np.testing.assert_array_equal(log.ddq, ddq)


@pytest.mark.parametrize(
    "text, match",
    [
        ("t,q_shoulder,q_elbow,tau_shoulder\n0,1,2,3\n", "no column 'tau_elbow'"),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,1,2,3,4\n0.1,1,nan,3,4\n",
            r"column 'q_elbow', line 3 \(sample 1\): 'nan' is not a finite number",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,1,2,3,4\n0.1,1,x,3,4\n",
            r"column 'q_elbow', line 3 \(sample 1\): 'x'",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,1,2,3,4\n0,1,2,3,4\n",
            r"column 't', line 3 \(sample 1\): time does not increase \(0.0 then 0.0\)",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,1,2,3,4\n\n\n0.08,1,2,3,4\n0.08,1,2,3,4\n",
            r"column 't', line 6 \(sample 2\): time does not increase \(0.08 then 0.08\)",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,1,2,3,4\n\n0.1,1,x,3,4\n",
            r"column 'q_elbow', line 4 \(sample 1\): 'x'",
        ),
        (
            "t q_shoulder q_elbow tau_shoulder\n0 1 2 3\n",
            "line 1: the header 't q_shoulder q_elbow tau_shoulder' is one column; separate the "
            "columns by commas, semicolons or tabs",
        ),
        (
            "t;q_shoulder;q_elbow;tau_shoulder;tau_elbow\n0;1;2;3;4\n0,1;1;2;3;4\n",
            r"column 't', line 3 \(sample 1\): '0,1' is not a finite number; write numbers with a "
            r"decimal point \(0.5, not 0,5\)",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow,dq_shoulder\n0,1,2,3,4,5\n0.1,1,2,3,4,5\n",
            "some dq_ columns but not 'dq_elbow'",
        ),
        (
            "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow,dq_shoulder,dq_elbow\n0,1,2,3,4,5,6\n"
            "0.1,1,2,3,4,5,6\n",
            "has dq but no ddq",
        ),
        ("", "is empty"),
    ],
)
def test_csv_errors_name_file_and_column(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(LogError, match=match) as info:
        read_log(path, JOINTS)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    assert "np." not in str(info.value)  # plain numbers, never numpy reprs


@pytest.mark.parametrize("sep", [";", "\t"], ids=["semicolon", "tab"])
def test_csv_with_semicolons_or_tabs_is_read(tmp_path, sep):
    t, q, dq, ddq, tau = _signals(30)
    path = tmp_path / "log.csv"
    path.write_text(csv_text(JOINTS, t, q=q, tau=tau).replace(",", sep))
    log = read_log(path, JOINTS)
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.tau, tau)
    np.testing.assert_array_equal(log.lines, np.arange(2, 32))


@pytest.mark.parametrize(
    "arrays, match",
    [
        ({"t": np.arange(3.0), "q": np.zeros((3, 2))}, "no array 'tau'"),
        (
            {"t": np.arange(3.0), "q": np.zeros((3, 3)), "tau": np.zeros((3, 2))},
            r"array 'q' has shape \(3, 3\)",
        ),
        (
            {"t": np.arange(3.0), "q": np.zeros((3, 2)), "tau": np.full((3, 2), np.inf)},
            r"array 'tau'\[0, 0\] is not finite",
        ),
        (
            {
                "t": np.arange(3.0),
                "q": np.zeros((3, 2)),
                "tau": np.zeros((3, 2)),
                "joint_names": np.array(["elbow", "shoulder"]),
            },
            "array 'joint_names'",
        ),
    ],
)
def test_npz_errors(tmp_path, arrays, match):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(LogError, match=match):
        read_log(path, JOINTS)


def test_missing_file(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "none.csv", JOINTS)


def test_samples_estimate_derivatives_and_trim(tmp_path):
    t, q, dq, ddq, tau = _signals()
    path = tmp_path / "log.csv"
    path.write_text(csv_text(JOINTS, t, q=q, tau=tau))
    s = samples(read_log(path, JOINTS), cutoff_hz=10.0)
    assert s.filtered and s.trimmed == 400
    keep = slice(400, len(t) - 400)
    np.testing.assert_array_equal(s.t, t[keep])
    np.testing.assert_allclose(s.dq, dq[keep], rtol=0, atol=1e-3)  # noise-free; of 2.8 rad/s
    np.testing.assert_allclose(s.ddq, ddq[keep], rtol=0, atol=0.05)  # of 27 rad/s^2
    np.testing.assert_allclose(s.tau, tau[keep], rtol=0, atol=1e-4)


def test_samples_need_uniform_steps_to_filter(tmp_path):
    t, q, _, _, tau = _signals()
    t = t.copy()
    t[10] += 1e-4
    path = tmp_path / "log.csv"
    path.write_text(csv_text(JOINTS, t, q=q, tau=tau))
    with pytest.raises(LogError, match="not uniform"):
        samples(read_log(path, JOINTS))


def test_samples_use_logged_derivatives_as_given(tmp_path):
    t, q, dq, ddq, tau = _signals(100)
    path = tmp_path / "log.npz"
    np.savez(path, t=t, q=q, tau=tau, dq=dq, ddq=ddq)
    s = samples(read_log(path, JOINTS))
    assert not s.filtered and s.trimmed == 0
    np.testing.assert_array_equal(s.ddq, ddq)
