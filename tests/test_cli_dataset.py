"""`interpnav dataset generate|info`: outputs, determinism, one-line errors (issue 3)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from interpnav.cli import main

SMALL_TOML = """
[dataset]
runs_per_command = 1
encounter_duration_s = 6.0
velocities_mps = [0.4, 0.8]
lanes_m = [-1, 0, 1]
"""


def _tree_digest(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.is_file() and p.name != ".lock"
    }


@pytest.fixture
def small_config(tmp_path: Path) -> Path:
    path = tmp_path / "library.toml"
    path.write_text(SMALL_TOML)
    return path


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_generate_then_info(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "lib"
    status, stdout, _ = _run(
        ["dataset", "generate", "--out", str(out), "--config", str(small_config), "--jobs", "1"],
        capsys,
    )
    assert status == 0
    assert f"to {out}" in stdout
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["metadata"]["velocities_mps"] == [0.4, 0.8]
    assert manifest["metadata"]["lanes_m"] == [-1.0, 0.0, 1.0]
    status, stdout, _ = _run(["dataset", "info", str(out)], capsys)
    assert status == 0
    assert "class balance per (velocity, lane)" in stdout
    rows = int(stdout.split("samples ")[1].split(":")[0])
    assert rows == sum(p["rows"] for p in manifest["parts"])


def test_generate_is_byte_identical_across_jobs(
    tmp_path: Path,
    small_config: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    digests = []
    for jobs in ("1", "2"):
        out = tmp_path / f"lib-{jobs}"
        argv = ["dataset", "generate", "--out", str(out), "--config", str(small_config)]
        status, _, _ = _run([*argv, "--jobs", jobs, "--seed", "5"], capsys)
        assert status == 0
        digests.append(_tree_digest(out))
    assert digests[0] == digests[1]
    assert any(name.endswith(".parquet") for name in digests[0])


def test_existing_output_needs_force(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "lib"
    argv = ["dataset", "generate", "--out", str(out), "--config", str(small_config), "--jobs", "1"]
    assert _run(argv, capsys)[0] == 0
    before = _tree_digest(out)
    status, _, stderr = _run(argv, capsys)
    assert status == 2
    assert "exists; pass --force" in stderr
    assert _tree_digest(out) == before


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[dataset]\nvelocities_mps = []\n", "velocity set is empty"),
        ("[dataset]\nrun_per_command = 3\n", "unknown key 'dataset.run_per_command'"),
        ("[world]\ndt_s = -0.1\n", "world.dt_s must be a positive number"),
    ],
)
def test_bad_config_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, expected: str
) -> None:
    config = tmp_path / "bad.toml"
    config.write_text(text)
    out = tmp_path / "lib"
    status, _, stderr = _run(
        ["dataset", "generate", "--out", str(out), "--config", str(config)], capsys
    )
    assert status == 2
    assert expected in stderr
    assert str(config) in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_info_on_missing_and_corrupt_datasets(
    tmp_path: Path, small_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, stderr = _run(["dataset", "info", str(tmp_path / "absent")], capsys)
    assert status == 2
    assert "absent" in stderr and len(stderr.strip().splitlines()) == 1

    out = tmp_path / "lib"
    argv = ["dataset", "generate", "--out", str(out), "--config", str(small_config), "--jobs", "1"]
    assert _run(argv, capsys)[0] == 0
    part = next(out.glob("part-*.parquet"))
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])
    before = _tree_digest(out)
    status, _, stderr = _run(["dataset", "info", str(out)], capsys)
    assert status == 2
    assert part.name in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert _tree_digest(out) == before

    manifest_path = out / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["schema_version"] = 999
    manifest_path.write_text(json.dumps(manifest))
    status, _, stderr = _run(["dataset", "info", str(out)], capsys)
    assert status == 2
    assert "schema" in stderr and "999" in stderr
