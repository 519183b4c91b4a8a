"""Broken and hostile URDFs: each is rejected with one clear line, nothing else happens.

The corpus is ``tests/data/bad_urdf/`` (one failure per file); ``expected.json`` maps each
file to the exact error class and a text the message must contain (the element). Two files
of many megabytes are generated into a temporary folder, not committed.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from armdyn.cli import main as cli_main
from armdyn.derive import errors
from armdyn.derive.reader import load_tree
from armdyn.derive.tree import MAX_LINKS

CORPUS = Path(__file__).resolve().parent / "data" / "bad_urdf"
EXPECTED: dict[str, dict[str, str]] = json.loads((CORPUS / "expected.json").read_text())
BAD_FILES = sorted(EXPECTED)
CLI_TIMEOUT = 20  # seconds; every file is rejected in well under one

# Run as real processes too (about 0.8 s each, in parallel): every kind of failure once and
# every hostile XML feature; the in-process CLI test covers each corpus file.
CLI_FILES = [
    "not_xml.urdf",
    "empty.urdf",
    "truncated.urdf",
    "invalid_utf8.urdf",
    "root_not_robot.urdf",
    "joint_missing_child_link.urdf",
    "link_duplicate_name.urdf",
    "joint_duplicate_name.urdf",
    "joint_no_name.urdf",
    "kinematic_loop.urdf",
    "several_roots.urdf",
    "joint_unknown_type.urdf",
    "joint_floating.urdf",
    "mimic_missing_joint.urdf",
    "mimic_itself.urdf",
    "axis_zero.urdf",
    "axis_nan.urdf",
    "joint_origin_xyz_nan.urdf",
    "mass_nan.urdf",
    "mass_negative.urdf",
    "mass_not_a_number.urdf",
    "inertia_not_psd.urdf",
    "inertia_triangle_violated.urdf",
    "no_movable_joint.urdf",
    "xxe_file_etc_passwd.urdf",
    "xxe_parameter_entity.urdf",
    "xinclude_etc_passwd.urdf",
    "entity_expansion_bomb.urdf",
    "nesting_too_deep.urdf",
    "too_many_movable_joints.urdf",
]
BIG_FILES = {  # generated: name -> (error class, element)
    "oversized_17MiB.urdf": ("URDFSyntaxError", "file"),
    "too_many_links_15MiB.urdf": ("URDFStructureError", "<robot>"),
}


def _secret_lines() -> list[str]:
    """Lines of files an XXE would try to leak; none may appear in any output."""
    lines = []
    for f in ("/etc/passwd", "/etc/hostname"):
        with contextlib.suppress(OSError):
            lines += [s for s in Path(f).read_text().splitlines() if len(s.strip()) >= 8]
    return lines


SECRETS = _secret_lines()


@pytest.fixture(scope="session")
def big_files(tmp_path_factory) -> dict[str, Path]:
    """Files of many megabytes: one over the size limit, one of 80 000 chained links."""
    folder = tmp_path_factory.mktemp("big_urdf")
    over = folder / "oversized_17MiB.urdf"
    with over.open("w") as f:
        f.write('<?xml version="1.0"?>\n<robot name="big">\n  <link name="base"/>\n')
        f.write(("  " + " " * 1022 + "\n") * (17 * 1024))
        f.write("</robot>\n")
    many = folder / "too_many_links_15MiB.urdf"
    with many.open("w") as f:
        f.write('<?xml version="1.0"?>\n<robot name="big">\n<link name="l0"/>\n')
        k, size = 0, 0
        while size < 15 * 2**20:
            k += 1
            text = (
                f'<link name="l{k}"/><joint name="j{k}" type="fixed"><parent link="l{k - 1}"/>'
                f'<child link="l{k}"/><origin xyz="0 0 0.001"/></joint>\n'
            )
            f.write(text)
            size += len(text)
        f.write("</robot>\n")
    assert over.stat().st_size > 17 * 2**20 and k > MAX_LINKS
    return {over.name: over, many.name: many}


def _check_message(msg: str, path: Path, element: str) -> None:
    assert "\n" not in msg and "\r" not in msg, msg
    assert str(path) in msg, msg
    assert element in msg, msg
    assert len(msg) < 400, msg
    for secret in SECRETS:
        assert secret not in msg


@pytest.mark.parametrize("fname", BAD_FILES)
def test_load_tree_rejects(fname):
    path = CORPUS / fname
    expected = EXPECTED[fname]
    with pytest.raises(errors.URDFError) as info:
        load_tree(path)
    assert type(info.value).__name__ == expected["error"], str(info.value)
    _check_message(str(info.value), path, expected["element"])
    assert info.value.element and expected["element"] in str(info.value)


@pytest.mark.parametrize("fname", sorted(BIG_FILES))
def test_load_tree_rejects_big_file(fname, big_files):
    cls, element = BIG_FILES[fname]
    with pytest.raises(errors.URDFError) as info:
        load_tree(big_files[fname])
    assert type(info.value).__name__ == cls
    _check_message(str(info.value), big_files[fname], element)


def test_expected_table_is_complete():
    on_disk = sorted(p.name for p in CORPUS.glob("*.urdf"))
    assert on_disk == BAD_FILES
    assert len(BAD_FILES) >= 30
    for fname, exp in EXPECTED.items():
        assert issubclass(getattr(errors, exp["error"]), errors.URDFError), fname
        assert exp["element"], fname
    assert set(CLI_FILES) <= set(BAD_FILES) and len(CLI_FILES) + len(BIG_FILES) <= 40


@pytest.mark.parametrize("fname", BAD_FILES)
def test_cli_in_process(fname, tmp_path, capsys):
    """Every corpus file through ``armdyn.cli.main``: exit 2, one line, nothing written."""
    out = tmp_path / "out"
    assert cli_main(["derive", str(CORPUS / fname), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("armdyn derive: error: "), captured.err
    assert not out.exists() or not any(out.iterdir())


MEMORY_LIMIT = 2 * 2**30  # address space of one CLI process: a bomb would hit it


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def _run_cli(path: Path, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "armdyn.cli", "derive", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=CLI_TIMEOUT,
        env=env,
        preexec_fn=_limit_memory,
    )


@pytest.fixture(scope="session")
def cli_runs(big_files, tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, Path]]:
    """All CLI processes at once (one per CLI file), so they overlap their start-up."""
    root = tmp_path_factory.mktemp("cli_out")
    paths = {f: CORPUS / f for f in CLI_FILES} | big_files
    jobs = {f: (p, root / f) for f, p in paths.items()}
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        futures = {f: pool.submit(_run_cli, p, out) for f, (p, out) in jobs.items()}
        return {f: (fut.result(), jobs[f][1]) for f, fut in futures.items()}


@pytest.mark.slow
@pytest.mark.parametrize("fname", CLI_FILES + sorted(BIG_FILES))
def test_cli_process(fname, cli_runs, big_files):
    proc, out = cli_runs[fname]
    path = big_files.get(fname, CORPUS / fname)
    element = BIG_FILES[fname][1] if fname in BIG_FILES else EXPECTED[fname]["element"]
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("armdyn derive: error: ")
    _check_message(lines[0], path, element)
    assert not out.exists() or not any(out.iterdir())


# ----------------------------------------------------------------- accepted oddities

_ARM = """<?xml version="1.0"?>
<robot name="ok">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {link_a}
</robot>
"""


@pytest.mark.parametrize(
    "link_a",
    [
        '<link name="a"/>',
        '<link name="a"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
        '<link name="a"><inertial><origin xyz="0.2 0 0"/><mass value="0.0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
    ],
    ids=["no_inertial", "zero_mass", "zero_mass_offset_com"],
)
def test_massless_link_is_accepted(tmp_path, link_a):
    path = tmp_path / "massless.urdf"
    path.write_text(_ARM.format(link_a=link_a))
    tree = load_tree(path)
    assert tree.joint_names == ["j1"]
    np.testing.assert_array_equal(tree.theta, np.zeros(10))


def test_geometry_and_doctype_in_a_comment_are_ignored(tmp_path):
    """Visuals, collisions and colors do not enter the dynamics: odd values there are fine."""
    link_a = (
        '<link name="a"><visual><geometry><box size="big"/></geometry>'
        '<material name="m"><color rgba="red"/></material></visual>'
        '<collision><geometry><mesh filename="file:///etc/passwd"/></geometry></collision>'
        '<inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<material name="x"><color rgba="1 2"/></material>'
        '<!-- <!DOCTYPE robot [<!ENTITY x "y">]> -->'
    )
    path = tmp_path / "odd.urdf"
    path.write_text(_ARM.format(link_a=link_a))
    assert load_tree(path).theta[0] == 1.0


def test_long_fixed_chain_loads(tmp_path):
    """3000 fixed joints in a row: no recursion limit, seconds at most."""
    parts = [
        '<robot name="chain"><link name="l0"/>',
        '<joint name="j" type="revolute"><parent link="l0"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    ]
    for k in range(1, 3001):
        parts.append(
            f'<link name="l{k}"><inertial><mass value="0.001"/>'
            '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
        )
        if k < 3000:
            parts.append(
                f'<joint name="f{k}" type="fixed"><parent link="l{k}"/>'
                f'<child link="l{k + 1}"/><origin xyz="0.001 0 0"/></joint>'
            )
    parts.append("</robot>")
    path = tmp_path / "chain.urdf"
    path.write_text("\n".join(parts))
    tree = load_tree(path)
    assert tree.nv == 1
    assert tree.theta[0] == pytest.approx(3.0)


def test_long_detached_loop_is_found_fast(tmp_path):
    n = 4000
    parts = [
        '<robot name="loop"><link name="base"/><link name="a"/>',
        '<joint name="j" type="revolute"><parent link="base"/><child link="a"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    ]
    parts += [f'<link name="l{k}"/>' for k in range(n)]
    parts += [
        f'<joint name="f{k}" type="fixed"><parent link="l{k}"/>'
        f'<child link="l{(k + 1) % n}"/></joint>'
        for k in range(n)
    ]
    path = tmp_path / "loop.urdf"
    path.write_text("\n".join(parts) + "</robot>")
    with pytest.raises(errors.URDFStructureError, match="kinematic loop"):
        load_tree(path)


def _tree_urdf(path: Path, parents: list[int]) -> Path:
    """A URDF whose movable joint k (1-based) hangs below link ``parents[k - 1]``."""
    parts = ['<robot name="t"><link name="l0"/>']
    for k, parent in enumerate(parents, start=1):
        parts.append(
            f'<link name="l{k}"><inertial><mass value="1"/><inertia ixx="0.01" '
            'ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
            f'<joint name="j{k}" type="revolute"><parent link="l{parent}"/>'
            f'<child link="l{k}"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    path.write_text("\n".join(parts) + "</robot>")
    return path


@pytest.mark.parametrize(
    ("parents", "refused"),
    [
        ([0] * 128, None),  # 128 joints on the root: accepted
        ([0] * 129, "129 movable joints, more than 128"),  # one more joint
        (list(range(44)), None),  # a chain of 44: 990 pairs
        (list(range(45)), "1035 pairs"),  # a chain of 45: 1035 pairs
    ],
    ids=["star-128", "star-129", "chain-44", "chain-45"],
)
def test_size_limits(tmp_path, parents, refused):
    """Joint count and the sum of depths (what the model's size grows with) are bounded,
    before any symbolic work: docs/robustness.md, "Size and time"."""
    path = _tree_urdf(tmp_path / "t.urdf", parents)
    if refused is None:
        assert load_tree(path).nv == len(parents)
        return
    with pytest.raises(errors.URDFStructureError, match=refused) as info:
        load_tree(path)
    _check_message(str(info.value), path, "<robot>")


def test_joint_moving_only_massless_links_is_kept_with_a_warning(tmp_path):
    """M is singular there (Romeo's fingers): one warning for the top of the massless
    subtree, the model kept (massless links are accepted on purpose)."""
    path = _tree_urdf(tmp_path / "t.urdf", [0, 1, 2, 3])
    text = path.read_text()
    for k in (3, 4):  # links l3, l4: no <inertial>
        start = text.index(f'<link name="l{k}">')
        text = text[:start] + f'<link name="l{k}"/>' + text[text.index("</link>", start) + 7 :]
    path.write_text(text)
    tree = load_tree(path)
    notes = [w for w in tree.warnings if "massless" in w]
    assert len(notes) == 1 and notes[0].startswith("joint 'j3' ") and "singular" in notes[0]
    M = np.asarray(_mass_matrix_at_zero(tree))
    assert np.all(M[2:, :] == 0.0) and np.linalg.eigvalsh(M[:2, :2]).min() > 0
    assert not [
        w
        for w in load_tree(_tree_urdf(tmp_path / "u.urdf", [0, 1, 2, 3])).warnings
        if "massless" in w
    ]


def test_massless_link_in_the_middle_of_a_chain_is_noted(tmp_path):
    """An <inertial> forgotten between two joints: the model is well defined (nothing below
    is massless), so one note naming the links is all that tells."""
    path = _tree_urdf(tmp_path / "t.urdf", [0, 1, 2, 3])
    text = path.read_text()
    for k in (1, 2):
        start = text.index(f'<link name="l{k}">')
        text = text[:start] + f'<link name="l{k}"/>' + text[text.index("</link>", start) + 7 :]
    path.write_text(text)
    assert load_tree(path).warnings == (
        "links 'l1', 'l2' have no mass but carry links with mass; give them an <inertial> if "
        "that is not meant",
    )
    assert load_tree(_tree_urdf(tmp_path / "u.urdf", [0, 1, 2, 3])).warnings == ()


def test_strict_inertia_check_names_every_impossible_link(tmp_path):
    path = _tree_urdf(tmp_path / "t.urdf", [0, 1, 2, 3])
    text = path.read_text()
    for k, bad in ((1, 'ixx="-0.01"'), (3, 'izz="0.05"')):  # not PSD; triangle violated
        start = text.index(f'<link name="l{k}">')
        link = text[start : text.index("</link>", start)]
        old = 'ixx="0.01"' if k == 1 else 'izz="0.01"'
        text = text.replace(link, link.replace(old, bad))
    path.write_text(text)
    with pytest.raises(errors.ImpossibleInertiaError) as info:
        load_tree(path)
    err = info.value
    assert err.links == ("l1", "l3") and isinstance(err, errors.URDFValueError)
    assert str(err) == (
        f"{path}: 2 links' <inertial> <inertia>: 'l1' is not positive semi-definite, 'l3' "
        "violates the triangle inequality of principal moments; check the signs of ixy, ixz, "
        "iyz and the diagonal; no rigid body has these moments; recompute the inertia (or "
        "derive with --inertia-check warn)"
    )
    kept = load_tree(path, inertia="warn").warnings
    assert [w.split(":")[0] for w in kept] == ["link 'l1'", "link 'l3'"]


def _mass_matrix_at_zero(tree):
    """M at q = 0 from the symbolic model (rows of joints moving nothing are zero)."""
    from armdyn.derive.regressor import build_model

    model = build_model(tree)
    return model.mass_matrix(np.zeros(tree.nv), tree.theta)
