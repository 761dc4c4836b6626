"""``preshape quality``: output and malformed files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from preshape.cli.main import main


def _write(tmp_path: Path, content: str) -> Path:
    path = tmp_path / "contacts.json"
    path.write_text(content)
    return path


def _tripod_file(tmp_path: Path) -> Path:
    angles = np.deg2rad([0.0, 120.0, 240.0])
    normals = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    contacts = [{"point": (0.04 * n).tolist(), "normal": n.tolist()} for n in normals]
    return _write(tmp_path, json.dumps({"contacts": contacts}))


def test_json_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["quality", str(_tripod_file(tmp_path)), "--mu", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"min_friction", "force_closure", "epsilon"}
    assert out["min_friction"] == pytest.approx(0.0, abs=1e-7)
    assert out["force_closure"] is True
    assert out["epsilon"] > 0.0
    assert main(["quality", str(_tripod_file(tmp_path)), "--mu", "0", "--json"]) == 0
    zero = json.loads(capsys.readouterr().out)
    assert zero["force_closure"] is False
    assert zero["epsilon"] == 0.0


def test_infeasible_min_friction_is_null(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    contacts = [{"point": [x, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]} for x in (-0.02, 0.0, 0.02)]
    path = _write(tmp_path, json.dumps({"contacts": contacts}))
    assert main(["quality", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["min_friction"] is None
    assert main(["quality", str(path)]) == 0
    assert "min_friction   none" in capsys.readouterr().out


def test_table_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["quality", str(_tripod_file(tmp_path))]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == ["min_friction", "force_closure", "epsilon"]
    assert "exact, planar" in lines[0]
    assert "yes" in lines[1]
    assert "40.0 mm" in lines[2]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("not json", "is not valid JSON"),
        ('{"points": []}', '"contacts" list'),
        ('{"contacts": [{"point": [0, 0, 0]}]}', 'must have "point" and "normal"'),
        ('{"contacts": [{"point": [0, 0], "normal": [1, 0, 0]}]}', "must be 3 numbers"),
        (
            '{"contacts": [{"point": [0, 0, NaN], "normal": [1, 0, 0]}, '
            '{"point": [1, 0, 0], "normal": [-1, 0, 0]}]}',
            "NaN is not a number JSON allows",
        ),
        (
            '{"contacts": [{"point": [0, 0, 0], "normal": [0, 0, 0]}, '
            '{"point": [1, 0, 0], "normal": [-1, 0, 0]}]}',
            "zero normal",
        ),
        ('{"contacts": [{"point": [0, 0, 0], "normal": [1, 0, 0]}]}', "at least 2 contacts"),
    ],
)
def test_malformed_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    assert main(["quality", str(_write(tmp_path, content))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("preshape quality: error: ")
    assert message in err


def test_missing_file_and_bad_mu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["quality", str(tmp_path / "absent.json")]) == 2
    assert "absent.json': no such file" in capsys.readouterr().err
    assert main(["quality", str(_tripod_file(tmp_path)), "--mu", "-1"]) == 2
    assert "--mu must be a finite number >= 0" in capsys.readouterr().err


TRIPOD = json.dumps(
    {
        "contacts": [
            {"point": [0.04, 0, 0], "normal": [1, 0, 0]},
            {"point": [-0.02, 0.035, 0], "normal": [-0.5, 0.866, 0]},
            {"point": [-0.02, -0.035, 0], "normal": [-0.5, -0.866, 0]},
        ]
    }
)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (TRIPOD.replace("0.04", str(10**400)).encode(), "is out of range (beyond ±2^63)"),
        (TRIPOD.replace("{", "[" * 100_000 + "]" * 100_000 + ", {", 1).encode(), "nested deeper"),
        (b'{"contacts": [], "note": "d\xe9j\xe0 vu"}', "is not UTF-8 text"),
        (TRIPOD.encode("utf-16"), "is not UTF-8 text"),
    ],
    ids=["huge-integer", "deep", "latin-1", "utf-16"],
)
def test_a_contacts_file_that_is_not_a_readable_document_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes, message: str
) -> None:
    path = tmp_path / "contacts.json"
    path.write_bytes(content)
    assert main(["quality", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"preshape quality: error: contacts file '{path}'" in err
    assert message in err
