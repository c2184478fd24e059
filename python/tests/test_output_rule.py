"""The CLI's output rule for every Python function that writes a file (io/run_files.hpp): an output
spelled as any input of the call — the same path, ./, a symlink, a hard link — is refused with
ValueError before anything is written, and every input is unchanged byte for byte. A record read
from a file remembers it: writing onto it, or checkpointing onto it, is writing onto an input. The
table below generates the cases over the writers, their inputs and the spellings."""
import json
import os

import pytest
import scipy.io

import bomhe

SPEC = {"base": "base.json", "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1},
                                      {"matrix": "A", "row": 2, "col": 2, "lo": 0, "hi": 1}],
        "budget": 4, "refine": False, "seed": 3}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """rec.csv, base.json (the spec's base model), spec.json and a learn result made from them."""
    d = tmp_path_factory.mktemp("rule")
    leak = bomhe.reference_system("leak")
    bomhe.write_record(d / "rec.csv", bomhe.simulate("leak", seed=2, steps=40))
    bomhe.write_model(d / "base.json", leak["model"], leak["Q"], leak["R"], leak["P0"])
    (d / "spec.json").write_text(json.dumps(SPEC))
    scipy.io.savemat(d / "rec.mat", {"y": bomhe.read_record(d / "rec.csv").y})
    return d


def learned(d):
    return bomhe.learn(bomhe.read_record(d / "rec.csv"), str(d / "spec.json"), progress=False)


# Each writer: the files it reads (inputs of the call) and how to write `out`.
WRITERS = {
    "write_record": (["rec.csv"], lambda d, out: bomhe.write_record(out, bomhe.read_record(d / "rec.csv"))),
    "Record.from_mat/write_record": (["rec.mat"], lambda d, out: bomhe.write_record(out, bomhe.Record.from_mat(d / "rec.mat", "y=y"))),
    "learn checkpoint": (["rec.csv", "spec.json", "base.json"],
                         lambda d, out: bomhe.learn(bomhe.read_record(d / "rec.csv"), str(d / "spec.json"),
                                                    progress=False, checkpoint=out)),
    "LearnResult.save": (["rec.csv", "spec.json", "base.json"], lambda d, out: learned(d).save(out)),
    "IdentifyResult.save": (["rec.csv"], lambda d, out: bomhe.identify(bomhe.read_record(d / "rec.csv"), order=2).save(out)),
}


def same(d, name):
    return d / name


def dot(d, name):
    return "./" + os.path.relpath(d / name)


def symlink(d, name):
    link = d / ("via-link" + os.path.splitext(name)[1])
    link.unlink(missing_ok=True)
    link.symlink_to(name)
    return link


def hardlink(d, name):
    link = d / ("via-hard" + os.path.splitext(name)[1])
    link.unlink(missing_ok=True)
    os.link(d / name, link)
    return link


SPELLINGS = {"the same path": same, "./ spelling": dot, "a symlink": symlink, "a hard link": hardlink}


def contents(d):
    return {p.name: (os.readlink(p) if p.is_symlink() else p.read_bytes()) for p in sorted(d.iterdir())}


@pytest.mark.parametrize("writer", sorted(WRITERS))
@pytest.mark.parametrize("spelling", sorted(SPELLINGS))
def test_an_output_spelled_as_an_input_is_refused(files, writer, spelling, monkeypatch):
    monkeypatch.chdir(files)
    inputs, write = WRITERS[writer]
    for name in inputs:
        out = SPELLINGS[spelling](files, name)
        before = contents(files)
        with pytest.raises(ValueError, match="is also an input of this run"):
            write(files, out)
        assert contents(files) == before, "%s onto %s as %s changed a file" % (writer, name, spelling)


def test_the_writers_still_write(files, tmp_path):
    for writer, (_, write) in sorted(WRITERS.items()):
        out = tmp_path / (writer.replace("/", "_").replace(" ", "_") + ".out")
        write(files, out)
        assert out.stat().st_size > 0, writer


def test_dash_and_full_devices(files):
    rec = bomhe.read_record(files / "rec.csv")
    with pytest.raises(ValueError, match=r"^-: path: '-' \(standard output\) is for the bomhe command"):
        bomhe.write_record("-", rec)
    with pytest.raises(OSError, match="/dev/full: cannot write: No space left on device"):
        bomhe.write_record("/dev/full", rec)
    with pytest.raises(ValueError, match="is a directory"):
        bomhe.write_record(files, rec)


def test_a_dangling_symlink_creates_its_target(files, tmp_path):
    (tmp_path / "link.csv").symlink_to("target.csv")
    bomhe.write_record(tmp_path / "link.csv", bomhe.read_record(files / "rec.csv"))
    assert (tmp_path / "link.csv").is_symlink()
    assert (tmp_path / "target.csv").read_text().startswith("t,y1")
