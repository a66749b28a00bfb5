"""The bad-input catalogue: every way a user can get femcheck's input wrong, each with the
answer it must get.

Each entry is run through ``femcheck.cli.main`` as the command line would run it, and is
asserted to end in exactly one of: exit 2 (a usage error, said once, before anything is
solved), exit 1 (a recorded failure, with the report and junit.xml written) or exit 0 (a
result). Its output must name the culprit (option, file, key, adapter, folder) and no
exception may escape ``main`` (that would be a traceback in front of the user).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest

from femcheck.cli import EXIT_FAIL, EXIT_PASS, EXIT_USAGE, main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FAULTS = "tests.fault_adapters"


@dataclass(frozen=True)
class BadInput:
    """One catalogue entry: the arguments (``{tmp}`` is the test's folder, ``{case}`` a
    case file written by ``prepare``), the exit status and the text naming the culprit."""

    id: str
    argv: tuple[str, ...]
    status: int
    culprit: str
    prepare: Callable[[Path], None] | None = None
    extra: tuple[str, ...] = field(default=())


def plate(edit: Callable[[str], str] = lambda text: text, name: str = "case.toml",
          mesh: bytes | None = None) -> Callable[[Path], None]:
    """Write examples/plate.toml, edited, as ``{tmp}/<name>`` beside a copy of plate.msh."""

    def prepare(folder: Path) -> None:
        if mesh is None:
            shutil.copy(EXAMPLES / "plate.msh", folder / "plate.msh")
        else:
            (folder / "plate.msh").write_bytes(mesh)
        (folder / name).write_text(edit((EXAMPLES / "plate.toml").read_text()))

    return prepare


def replace(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, f"the example no longer holds {old!r}"
        return text.replace(old, new)

    return edit


def append(extra: str) -> Callable[[str], str]:
    return lambda text: text + "\n" + extra + "\n"


def json_case(description: dict | str) -> Callable[[Path], None]:
    def prepare(folder: Path) -> None:
        shutil.copy(EXAMPLES / "plate.msh", folder / "plate.msh")
        text = description if isinstance(description, str) else json.dumps(description)
        (folder / "case.json").write_text(text)

    return prepare


RUN = ("run",)
CASE = ("run", "--case-file", "{tmp}/case.toml", "--adapters", "reference")
CASE_JSON = ("run", "--case-file", "{tmp}/case.json", "--adapters", "reference")
PLATE_JSON = {"mesh": "plate.msh", "E": 200.0, "nu": 0.25, "plane": "stress",
              "dirichlet": [{"boundary": "left", "components": [0, 1]}]}

CATALOGUE = [
    # --- command-line options of `run` ------------------------------------------------
    BadInput("unknown-case", RUN + ("--cases", "no-such-case"), EXIT_USAGE, "no-such-case"),
    BadInput("empty-cases", RUN + ("--cases", ","), EXIT_USAGE, "--cases"),
    BadInput("mesh-file-without-file", RUN + ("--cases", "mesh_file"), EXIT_USAGE, "--case-file"),
    BadInput("unknown-adapter", RUN + ("--adapters", "no-such-adapter"), EXIT_USAGE,
             "no-such-adapter"),
    BadInput("levels-words", RUN + ("--levels", "one,two"), EXIT_USAGE, "--levels"),
    BadInput("levels-negative", RUN + ("--levels", "-1"), EXIT_USAGE, "--levels"),
    BadInput("levels-empty", RUN + ("--levels", ""), EXIT_USAGE, "--levels"),
    BadInput("levels-float", RUN + ("--levels", "1.5"), EXIT_USAGE, "--levels"),
    BadInput("ranks-zero", RUN + ("--ranks", "0"), EXIT_USAGE, "--ranks"),
    BadInput("ranks-negative", RUN + ("--ranks", "-3"), EXIT_USAGE, "--ranks"),
    BadInput("solver-unknown", RUN + ("--solver", "gauss-seidel"), EXIT_USAGE, "gauss-seidel"),
    BadInput("param-without-value", RUN + ("--param", "E"), EXIT_USAGE, "--param"),
    BadInput("param-without-name", RUN + ("--param", "=3"), EXIT_USAGE, "--param"),
    BadInput("param-unknown", RUN + ("--cases", "square", "--param", "nosuch=1"), EXIT_USAGE,
             "nosuch"),
    BadInput("param-nu-text", RUN + ("--cases", "square", "--param", "nu=abc"), EXIT_USAGE, "nu"),
    BadInput("param-nu-half", RUN + ("--cases", "square", "--param", "nu=0.5"), EXIT_USAGE, "nu"),
    BadInput("param-E-negative", RUN + ("--cases", "square", "--param", "E=-1"), EXIT_USAGE, "E"),
    BadInput("param-E-nan", RUN + ("--cases", "square", "--param", "E=nan"), EXIT_USAGE, "E"),
    BadInput("timeout-nan", RUN + ("--timeout", "nan"), EXIT_USAGE, "--timeout"),
    BadInput("timeout-zero", RUN + ("--timeout", "0"), EXIT_USAGE, "--timeout"),
    BadInput("timeout-inf", RUN + ("--timeout", "inf"), EXIT_USAGE, "--timeout"),
    BadInput("timeout-text", RUN + ("--timeout", "soon"), EXIT_USAGE, "--timeout"),
    BadInput("fit-levels-one", RUN + ("--fit-levels", "1"), EXIT_USAGE, "--fit-levels"),
    BadInput("case-file-missing", RUN + ("--case-file", "/no/such/file.toml"), EXIT_USAGE,
             "/no/such/file.toml"),
    BadInput("case-file-twice", ("run", "--case-file", "{tmp}/case.toml", "--case-file",
                                 "{tmp}/../{tmpname}/case.toml"), EXIT_USAGE, "twice", plate()),
    BadInput("unknown-option", RUN + ("--frobnicate",), EXIT_USAGE, "--frobnicate"),
    BadInput("unknown-command", ("frobnicate",), EXIT_USAGE, "frobnicate"),
    # --- the other commands --------------------------------------------------------------
    BadInput("dynamics-levels-negative", ("dynamics", "--levels", "-1"), EXIT_USAGE, "--levels"),
    BadInput("dynamics-levels-text", ("dynamics", "--levels", "x"), EXIT_USAGE, "--levels"),
    BadInput("dynamics-levels-empty", ("dynamics", "--levels", ""), EXIT_USAGE, "--levels"),
    BadInput("bench-levels-text", ("bench", "--levels", "one"), EXIT_USAGE, "--levels"),
    BadInput("bench-repeats-zero", ("bench", "--repeats", "0"), EXIT_USAGE, "--repeats"),
    BadInput("bench-targets-text", ("bench", "--targets", "abc"), EXIT_USAGE, "--targets"),
    BadInput("bench-timeout-inf", ("bench", "--timeout", "inf"), EXIT_USAGE, "--timeout"),
    BadInput("bench-case-without-exact", ("bench", "--cases", "square"), EXIT_USAGE, "square"),
    BadInput("stress-unknown-study", ("stress", "--studies", "nosuch"), EXIT_USAGE, "nosuch"),
    # --- case files ----------------------------------------------------------------------
    BadInput("case-E-text", CASE, EXIT_USAGE, "E", plate(replace("E = 200.0", 'E = "abc"'))),
    BadInput("case-E-bool", CASE, EXIT_USAGE, "E", plate(replace("E = 200.0", "E = true"))),
    BadInput("case-E-zero", CASE, EXIT_USAGE, "E", plate(replace("E = 200.0", "E = 0.0"))),
    BadInput("case-nu-too-large", CASE, EXIT_USAGE, "nu", plate(replace("nu = 0.25", "nu = 0.75"))),
    BadInput("case-no-mesh-key", CASE, EXIT_USAGE, "mesh",
             plate(replace('mesh = "plate.msh"', ""))),
    BadInput("case-mesh-missing", CASE, EXIT_USAGE, "nosuch.msh",
             plate(replace('mesh = "plate.msh"', 'mesh = "nosuch.msh"'))),
    BadInput("case-mesh-garbage", CASE, EXIT_USAGE, "plate.msh",
             plate(mesh=b"not a mesh at all\n")),
    BadInput("case-unknown-key", CASE, EXIT_USAGE, "frobnicate", plate(append("frobnicate = 1"))),
    BadInput("case-plane-unknown", CASE, EXIT_USAGE, "plane",
             plate(replace('plane = "stress"', 'plane = "strainy"'))),
    BadInput("case-thickness-negative", CASE, EXIT_USAGE, "thickness",
             plate(replace("thickness = 0.5", "thickness = -0.5"))),
    BadInput("case-toml-syntax", CASE, EXIT_USAGE, "case.toml", plate(append("E = = 3"))),
    BadInput("case-dirichlet-no-boundary", CASE, EXIT_USAGE, "boundary",
             plate(replace('boundary = "left"\n', ""))),
    BadInput("case-dirichlet-unknown-group", CASE, EXIT_USAGE, "nosuch",
             plate(replace('boundary = "left"', 'boundary = "nosuch"'))),
    BadInput("case-dirichlet-component-5", CASE, EXIT_USAGE, "components",
             plate(replace("components = [0, 1]", "components = [5]"))),
    BadInput("case-dirichlet-component-text", CASE, EXIT_USAGE, "components",
             plate(replace("components = [0, 1]", 'components = ["x"]'))),
    BadInput("case-dirichlet-value-length", CASE, EXIT_USAGE, "value",
             plate(replace("components = [0, 1]", "components = [0, 1]\nvalue = [0.0]"))),
    BadInput("case-dirichlet-not-a-list", CASE, EXIT_USAGE, "dirichlet",
             plate(lambda text: 'dirichlet = "left"\n' + text.split("[[dirichlet]]")[0]
                   + "[[tractions]]" + text.split("[[tractions]]")[1].split("[probes")[0])),
    BadInput("case-traction-pressure-and-value", CASE, EXIT_USAGE, "pressure",
             plate(replace("value = [1.0, -0.2]", "value = [1.0, -0.2]\npressure = 1.0"))),
    BadInput("case-traction-pressure-expression", CASE, EXIT_USAGE, "__import__",
             plate(replace("value = [1.0, -0.2]", "pressure = \"__import__('os')\""))),
    BadInput("case-traction-value-length", CASE, EXIT_USAGE, "value",
             plate(replace("value = [1.0, -0.2]", "value = [1.0, -0.2, 3.0]"))),
    BadInput("case-traction-value-text", CASE, EXIT_USAGE, "value",
             plate(replace("value = [1.0, -0.2]", 'value = ["a", "b"]'))),
    BadInput("case-body-force-length", CASE, EXIT_USAGE, "body_force",
             plate(replace("thickness = 0.5", "thickness = 0.5\nbody_force = [1.0]"))),
    BadInput("case-probe-component-3", CASE, EXIT_USAGE, "component",
             plate(replace("component = 1", "component = 3"))),
    BadInput("case-probe-point-length", CASE, EXIT_USAGE, "point",
             plate(replace("point = [3.0, 1.0]", "point = [3.0]"))),
    BadInput("case-probe-point-outside", CASE, EXIT_USAGE, "point",
             plate(replace("point = [3.0, 1.0]", "point = [30.0, 10.0]"))),
    BadInput("case-probe-no-location", CASE, EXIT_USAGE, "corner_uy",
             plate(replace("point = [3.0, 1.0]\n", ""))),
    BadInput("case-probe-node-out-of-range", CASE, EXIT_USAGE, "node",
             plate(replace("point = [3.0, 1.0]", "node = 100000"))),
    BadInput("case-no-dirichlet", CASE, EXIT_USAGE, "rigid",
             plate(lambda text: text.split("[[dirichlet]]")[0] + "[[tractions]]"
                   + text.split("[[tractions]]")[1])),
    BadInput("case-json-syntax", CASE_JSON, EXIT_USAGE, "case.json",
             json_case('{"mesh": "plate.msh",')),
    BadInput("case-json-list", CASE_JSON, EXIT_USAGE, "case.json", json_case("[1, 2, 3]")),
    BadInput("case-json-dirichlet-strings", CASE_JSON, EXIT_USAGE, "dirichlet",
             json_case(PLATE_JSON | {"dirichlet": ["left"]})),
    BadInput("case-json-nu-null", CASE_JSON, EXIT_USAGE, "nu",
             json_case(PLATE_JSON | {"nu": None})),
]


def a_file(name: str) -> Callable[[Path], None]:
    return lambda folder: (folder / name).write_text("not a folder\n")


def corrupt_baseline(folder: Path) -> None:
    (folder / "baselines").mkdir()
    (folder / "baselines" / "square.json").write_text("{ not json")


SQUARE = ("run", "--cases", "square", "--levels", "0")


def misbehaving(adapter: str, *said: str) -> BadInput:
    """A framework adapter breaking the Solution contract: a failed run naming it, with the
    oracle's results, the report and junit.xml kept."""
    name = f"{FAULTS}:{adapter}"
    return BadInput(f"adapter-{adapter}", SQUARE + ("--adapters", f"reference,{name}"), EXIT_FAIL,
                    name, extra=said)


CATALOGUE += [
    # --- misbehaving adapters (run in isolated children, through the real path) ------------
    misbehaving("FlatDisplacementAdapter", "shape"),
    misbehaving("NoDisplacementAdapter", "displacement"),
    misbehaving("NanDisplacementAdapter", "finite"),
    misbehaving("HugeDisplacementAdapter", "overflow"),
    misbehaving("StringDisplacementAdapter", "displacement"),
    misbehaving("ObjectDisplacementAdapter", "cannot be read back"),
    misbehaving("WrongReactionsAdapter", "reactions"),
    misbehaving("NanEnergyAdapter", "energy"),
    misbehaving("NegativeEnergyAdapter", "energy"),
    misbehaving("UnknownStatusAdapter", "status"),
    misbehaving("OtherCaseAdapter", "case"),
    misbehaving("NoneAdapter", "NoneType"),
    misbehaving("DictAdapter", "dict"),
    misbehaving("RaisingSolveAdapter", "RuntimeError"),
    # --timeout 10: it also bounds the reference's own solve in the same run (child start-up
    # up to ~6 s on a loaded machine); the hang is cut at 10 s either way.
    BadInput("adapter-hangs-in-solve",
             SQUARE + ("--adapters", f"reference,{FAULTS}:HangingSolveAdapter", "--timeout", "10"),
             EXIT_FAIL, "timed out"),
    BadInput("adapter-hangs-in-available",
             SQUARE + ("--adapters", f"reference,{FAULTS}:HangingAvailableAdapter",
                       "--timeout", "10"), EXIT_FAIL, "available()"),
    BadInput("adapter-module-missing", SQUARE + ("--adapters", "reference,no_such_module:Adapter"),
             EXIT_USAGE, "no_such_module"),
    BadInput("adapter-class-missing", SQUARE + ("--adapters", f"reference,{FAULTS}:NoSuchClass"),
             EXIT_USAGE, "NoSuchClass"),
    BadInput("adapter-not-an-adapter", SQUARE + ("--adapters", f"reference,{FAULTS}:NotAnAdapter"),
             EXIT_USAGE, "NotAnAdapter"),
    # --- faults of the places a run writes to ---------------------------------------------
    BadInput("report-dir-is-a-file",
             SQUARE + ("--adapters", "reference", "--report-dir", "{tmp}/afile"),
             EXIT_USAGE, "afile", a_file("afile")),
    BadInput("report-dir-under-a-file", SQUARE + ("--adapters", "reference", "--report-dir",
                                                  "{tmp}/afile/report"),
             EXIT_USAGE, "afile", a_file("afile")),
    BadInput("baseline-dir-is-a-file",
             SQUARE + ("--adapters", "reference", "--baseline-dir", "{tmp}/afile"),
             EXIT_USAGE, "afile", a_file("afile")),
    BadInput("cache-dir-unwritable",
             SQUARE + ("--adapters", "reference", "--cache-dir", "{tmp}/afile/cache"),
             EXIT_PASS, "cannot be written", a_file("afile")),
    BadInput("baseline-corrupt", SQUARE + ("--adapters", "reference"), EXIT_FAIL, "square.json",
             corrupt_baseline),
]


def _expand(argv: tuple[str, ...], folder: Path) -> list[str]:
    return [arg.replace("{tmp}", str(folder)).replace("{tmpname}", folder.name) for arg in argv]


@pytest.mark.parametrize("entry", CATALOGUE, ids=[entry.id for entry in CATALOGUE])
def test_bad_input_gets_a_clear_answer(entry: BadInput, tmp_path: Path, capsys) -> None:
    if entry.prepare is not None:
        entry.prepare(tmp_path)
    report = tmp_path / "report"
    argv = _expand(entry.argv, tmp_path)
    if argv[0] == "run":  # the entry's own options come last, so they win
        argv[1:1] = ["--report-dir", str(report), "--cache-dir", str(tmp_path / "cache"),
                     "--baseline-dir", str(tmp_path / "baselines"), "--quiet"]
    try:
        status = main(argv)
    except SystemExit as exit_:  # argparse's own usage errors
        status = exit_.code
    captured = capsys.readouterr()
    said = captured.out + captured.err
    assert status == entry.status, said
    assert entry.culprit in said, said
    for words in entry.extra:
        assert words in said, said
    assert "Traceback" not in said
    if status == EXIT_USAGE and argv[0] == "run":
        assert said.count("error:") == 1, said
        assert not report.exists(), "a usage error is found before anything is solved"
    if status == EXIT_FAIL:
        assert (report / "index.html").exists() and (report / "junit.xml").exists()
        results = json.loads((report / "results.json").read_text())
        assert any(row["adapter"] == "reference" and row["status"] == "ok" for row in results)


def test_catalogue_is_large_and_distinct() -> None:
    """The issue asks for at least 60 distinct inputs."""
    assert len({entry.id for entry in CATALOGUE}) == len(CATALOGUE)
    assert len({(entry.argv, entry.prepare) for entry in CATALOGUE}) == len(CATALOGUE)
    assert len(CATALOGUE) >= 60


def test_a_valid_case_file_still_runs(tmp_path: Path, capsys) -> None:
    """The negative control: the unedited example passes, so the entries above fail for
    their one edit and not for the way they are run."""
    plate()(tmp_path)
    argv = _expand(CASE, tmp_path) + ["--report-dir", str(tmp_path / "report"), "--cache-dir",
                                      str(tmp_path / "cache"), "--baseline-dir",
                                      str(tmp_path / "baselines"), "--quiet"]
    assert main(argv) == EXIT_PASS, capsys.readouterr()
