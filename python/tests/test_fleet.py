"""bomhe.fleet against the command: the same files and summary for the same manifest, a bad row
failing alone, and a second run skipping the complete rows (docs/scale-out.md)."""
import json

import bomhe


def _untimed(v):
    if isinstance(v, dict):
        return {k: _untimed(x) for k, x in v.items()
                if "seconds" not in k and not (k == "model" and isinstance(x, str))}
    if isinstance(v, list):
        return [_untimed(x) for x in v]
    return v


def _manifest(tmp_path, cli):
    for s in (1, 2):
        cli("simulate", "--system", "leak", "--steps", 30 + 10 * s, "--seed", s, "-o", tmp_path / ("rec%d.csv" % s),
            "--model-out", tmp_path / "model.json")
    (tmp_path / "spec.json").write_text(json.dumps({
        "base": "model.json", "seed": 5, "budget": 12, "refine_evaluations": 8, "batch": 2,
        "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1}]}))
    (tmp_path / "bad.csv").write_text("t,y1\n0,1\n")
    (tmp_path / "fleet.csv").write_text(
        "name,record,spec,validation\na,rec1.csv,spec.json,rec2.csv\nbad,bad.csv,spec.json,\nb,rec2.csv,spec.json,\n")
    return tmp_path / "fleet.csv"


def test_fleet_matches_cli(tmp_path, cli):
    manifest = _manifest(tmp_path, cli)
    s = bomhe.fleet(manifest, tmp_path / "py", quiet=True)
    assert (s["ok"], s["failed"], s["skipped"]) == (2, 1, 0)
    assert [r["status"] for r in s["rows"]] == ["ok", "failed", "ok"]
    assert "bad.csv" in s["rows"][1]["message"]
    cli("fleet", "--manifest", manifest, "--out", tmp_path / "cli", "-q", expect=1)
    for name in ("a.json", "a.validation.json", "b.json", "b.validation.json", "summary.json"):
        py = json.loads((tmp_path / "py" / name).read_text())
        cl = json.loads((tmp_path / "cli" / name).read_text())
        assert _untimed(py) == _untimed(cl), name
    again = bomhe.fleet(manifest, tmp_path / "py", quiet=True)
    assert again["skipped"] == 2  # the failed row runs again, the complete ones do not
