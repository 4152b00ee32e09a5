"""The command line's one error path, by property: whatever the arguments or the config, a
bad input ends in exit status 2 with one message and no traceback; what passes every check
reaches its job. And exit status 3 (a diverged simulation) with `--force` to run it again.

Run on its own: `pytest -n 0 tests/test_cli_inputs.py`.
"""

import copy
import json
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hexjax import cli
from hexjax.errors import InputError
from hexjax.files import pose_csv
from hexjax.files.runs import run_directory
from hexjax.jobs import plan, simulate, workspace
from hexjax.mjx import mjcf
from tests.helpers import DEFAULT_CONFIG, printed
from tests.test_config import _VALUES, _leaf_paths


class _ReachedJob(Exception):
    """Raised in place of a job: the input passed every check before it."""


def _reached(*args, **kwargs):
    raise _ReachedJob


def _fake_run_config(config, seed=0):
    """`simulate.run_config` up to its first expensive step: a CSV reference is read (and
    checked), then the job is reached."""
    if config.simulation.reference != "thesis":
        pose_csv.read_pose_csv(config.simulation.reference)
    raise _ReachedJob


@pytest.fixture
def no_jobs(monkeypatch):
    """Every job entry point raises `_ReachedJob`; XLA_FLAGS restored after the test."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(workspace, "run", _reached)
    monkeypatch.setattr(plan, "run", _reached)
    monkeypatch.setattr(simulate, "run_config", _fake_run_config)
    monkeypatch.setattr(simulate, "run_cases", _reached)
    monkeypatch.setattr(mjcf, "write", _reached)  # export-mjcf's job, after convert.model


# --- inputs on disk, named by placeholders in the argument grammar -------------------------

THESIS = yaml.safe_load(DEFAULT_CONFIG.read_text())


def _write_inputs(root: Path) -> dict[str, Path]:
    """The files and folders the grammar's placeholders name, written under `root`."""
    root.mkdir(parents=True, exist_ok=True)
    paths = {
        "thesis": DEFAULT_CONFIG,
        "nowhere": root / "no" / "such.yaml",
        "empty_dir": root / "empty",
        "bad_yaml": root / "bad.yaml",
        "list_yaml": root / "list.yaml",
        "binary": root / "binary.yaml",
        "bad_config": root / "bad_config.yaml",
        "csv_ok": root / "ok.csv",
        "csv_missing": root / "missing_columns.csv",
        "csv_nan": root / "nan.csv",
        "case_ok": root / "case_ok.yaml",
        "case_bad_base": root / "case_bad_base.yaml",
        "case_bad_value": root / "case_bad_value.yaml",
        "params_ok": root / "params_ok.yaml",
        "params_bad": root / "params_bad.yaml",
        "params_other": root / "params_other.yaml",
    }
    paths["empty_dir"].mkdir(exist_ok=True)
    paths["bad_yaml"].write_text("geometry: [unclosed\n  rod: {\n")
    paths["list_yaml"].write_text("- 1\n- 2\n")
    paths["binary"].write_bytes(b"\xff\xfe\x00\x81geometry\x00\xc3")
    bad = copy.deepcopy(THESIS)
    bad["geometry"]["rod_length_mm"] = -3
    paths["bad_config"].write_text(yaml.safe_dump(bad))
    paths["csv_ok"].write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n0.5,0.001,0,0,0,0,0\n")
    paths["csv_missing"].write_text("t,x,y,z\n0,0,0,0\n1,0,0,0\n")
    paths["csv_nan"].write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,nan,0,0,0,0,0\n")
    base = os.path.relpath(DEFAULT_CONFIG, root)
    paths["case_ok"].write_text(f"base: {base}\ntitle: ok\nsimulation: {{duration_s: 0.1}}\n")
    paths["case_bad_base"].write_text("base: no/such/base.yaml\n")
    paths["case_bad_value"].write_text(f"base: {base}\nsimulation: {{duration_s: -1}}\n")
    paths["params_ok"].write_text("control: {switching_gain_N_m: 2}\n")
    paths["params_bad"].write_text("control: {switching_gain_N_m: -1, bogus: 3}\n")
    paths["params_other"].write_text("geometry: {rod_length_mm: 900}\n")
    return paths


def _write_run_dirs(root: Path) -> dict[str, Path]:
    """Run folders in known states, written afresh for each example (a run may change them)."""
    finished, interrupted = root / "finished", root / "interrupted_plan"
    not_a_dir = root / "a_file"
    for path, manifest in [
        (finished, {"verb": "workspace", "seed": 0, "status": "ok", "command": ["hexjax"]}),
        (interrupted, {"verb": "plan", "seed": 3, "status": "interrupted", "command": ["hexjax"]}),
    ]:
        path.mkdir(parents=True, exist_ok=True)
        (path / "manifest.json").write_text(json.dumps(manifest))
    (interrupted / "config.yaml").write_text(DEFAULT_CONFIG.read_text())
    not_a_dir.write_text("not a folder\n")
    return {"finished": finished, "interrupted_plan": interrupted, "a_file": not_a_dir}


# --- the argument grammar -------------------------------------------------------------------

_TEXT = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=6
)  # a command line can hold no NUL
_NUMBERS = st.sampled_from(
    "1 8 0 -1 -7 1e3 1.5 nan inf -inf 0x10 99999999999999999999999999 9223372036854775807 "
    "9223372036854775808".split()
    + ["", " 3"]
)
_COUNT = st.one_of(_NUMBERS, st.integers(-(10**30), 10**30).map(str), _TEXT)
_FLOAT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["0", "-50", "50", "1e6", "abc", ""]),
)
_TARGET = st.one_of(
    st.sampled_from(
        "-50,50,-20,-4,-6,-5 0,0,0,0,0,0 10,0,5,1,1,1 5000,0,0,0,0,0 0,0,0,0,0,179 1,2,3 "
        "a,b,c,d,e,f".split()
        + [""]
    ),
    st.lists(_FLOAT, min_size=0, max_size=8).map(",".join),
    st.lists(st.floats(-300, 300), min_size=6, max_size=6).map(lambda v: ",".join(map(str, v))),
)
_CONFIG = st.sampled_from(
    "{thesis} {nowhere} {empty_dir} {bad_yaml} {list_yaml} {binary} {bad_config} {csv_ok}".split()
    + [""]
)
_OUT = st.sampled_from("{fresh} {fresh} {finished} {a_file} {a_file}/sub {nested}".split())
_RESUME = st.sampled_from(
    "{interrupted_plan} {interrupted_plan} {finished} {empty_dir} {nowhere} {a_file}".split()
)
_CASE = st.sampled_from(
    "case1 case3-smc nope {case_ok} {case_ok} {case_bad_base} {case_bad_value} {bad_yaml} "
    "{list_yaml} {binary} {empty_dir}".split()
    + [""]
)
_REFERENCE = st.sampled_from(
    ["{csv_ok}", "{csv_missing}", "{csv_nan}", "{nowhere}", "{bad_yaml}", "{binary}", ""]
)
_PARAMS = st.sampled_from(
    "{params_ok} {params_bad} {params_other} {bad_yaml} {list_yaml} {nowhere} {binary}".split()
)
_PLANT = st.sampled_from(["analytic", "mjx", "bogus", ""])

OPTIONS = {  # option -> strategy of its value (None: a flag)
    "--config": _CONFIG,
    "--out": _OUT,
    "--seed": _COUNT,
    "--samples": _COUNT,
    "--target": _TARGET,
    "--particles": _COUNT,
    "--iterations": _COUNT,
    "--resume": _RESUME,
    "--case": _CASE,
    "--all": None,
    "--reference": _REFERENCE,
    "--controller-params": _PARAMS,
    "--plant": _PLANT,
    "--force": None,
    "--debug": None,
}
COMMON = ["--config", "--out", "--seed", "--force", "--debug"]
VERB_OPTIONS = {
    "workspace": COMMON + ["--samples"],
    "export-mjcf": COMMON,
    "plan": COMMON + ["--target", "--particles", "--iterations", "--resume"],
    "simulate": COMMON
    + ["--case", "--all", "--reference", "--controller-params", "--plant", "--resume"],
}
_STRAY = st.sampled_from(["--bogus", "--bogus=1", "-z", "stray", "--", "--out="])


@st.composite
def _option(draw, verb):
    """One option's tokens: mostly the verb's own, at times another verb's or an unknown one."""
    kind = draw(st.sampled_from(["own"] * 8 + ["other", "stray"]))
    if kind == "stray":
        return [draw(_STRAY)]
    names = VERB_OPTIONS[verb] if kind == "own" else list(OPTIONS)
    name = draw(st.sampled_from(names))
    values = OPTIONS[name]
    if values is None:
        return [name]
    form = draw(st.sampled_from(["spaced"] * 6 + ["equals", "missing"]))
    if form == "missing":
        return [name]
    value = draw(values)
    return [f"{name}={value}"] if form == "equals" else [name, value]


@st.composite
def _argv(draw):
    verb = draw(st.sampled_from(list(VERB_OPTIONS)))
    tokens = [verb, "--out", "{fresh}"]  # never the default runs/<verb>-<time>
    for _ in range(draw(st.integers(0, 5))):
        tokens += draw(_option(verb))
    return tokens


def _fill(token: str, paths: dict[str, Path], fresh: Path) -> str:
    for name, path in paths.items():
        token = token.replace(f"{{{name}}}", str(path))
    return token.replace("{fresh}", str(fresh))


_examples = iter(range(10**9))


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(tokens=_argv())
def test_arguments_end_in_a_message_or_reach_the_job(tokens, tmp_path, no_jobs, capsys):
    paths = _write_inputs(tmp_path / "inputs")
    paths |= _write_run_dirs(tmp_path / "runs")
    paths["nested"] = tmp_path / "runs" / "deep" / "er"
    fresh = tmp_path / "runs" / f"out{next(_examples)}"
    argv = [_fill(token, paths, fresh) for token in tokens]
    capsys.readouterr()
    stray = [Path.cwd() / name for name in ("manifest.json", "config.yaml")]  # a run here
    assert not any(p.exists() for p in stray), f"{stray} there before the example"
    try:
        status = cli.main(argv)
    except _ReachedJob:
        event(f"{argv[0]}: reached the job")
        status = None  # every check up to the job passed
    except InputError:
        assert "--debug" in argv, f"InputError raised without --debug: {argv}"
        status = None
    finally:
        written = [p.name for p in stray if p.exists()]
        for path in stray:  # this example's, as none was there before it
            path.unlink(missing_ok=True)
        assert not written, f"{argv}: a run written into the working directory: {written}"
    if status is None:
        return
    out, err = capsys.readouterr()
    event(f"{argv[0]}: exit {status}")
    assert status == 2, f"{argv}: exit status {status}\n{out}{err}"
    assert (out + err).strip(), f"{argv}: exit 2 without a message"
    assert "Traceback" not in out + err, f"{argv}: traceback printed\n{out}{err}"


@pytest.mark.parametrize(
    "args, says",
    [
        (["--config", "{binary}", "--out", "{fresh}"], "cannot read config"),
        (["--out", "{a_file}"], "is a file, not a run folder"),
        (["--out", "{a_file}/sub"], "cannot make the run folder"),
        (["--out="], "an empty path"),
    ],
    ids=["binary config", "out is a file", "out under a file", "empty out"],
)
def test_unreadable_config_and_unmakeable_out_exit_2(args, says, tmp_path, no_jobs, capsys):
    paths = _write_inputs(tmp_path / "inputs") | _write_run_dirs(tmp_path / "runs")
    argv = ["workspace", *(_fill(a, paths, tmp_path / "runs" / "fresh") for a in args)]
    capsys.readouterr()
    assert cli.main(argv) == 2
    said = printed(capsys)
    assert says in said, said


# --- configs through a real command ---------------------------------------------------------

_UNITS = ["_mm", "_m", "_in", "_deg", "_rad", "_kg", "_s", "", "_N_m"]
_SCALES = [-1.0, 0.0, 1e-9, 1e-3, 1e3, 1e9, 1e300, float("nan"), float("inf")]


def _mutate(data, draw) -> object:
    """`data` (the thesis config as a dict) with 1–3 random changes."""
    mutated = copy.deepcopy(data)
    paths = list(_leaf_paths(data))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        node = mutated
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict) or path[-1] not in node:
            continue  # an earlier change removed it
        key = path[-1]
        change = draw(st.sampled_from(["value", "scale", "unit", "delete", "extra", "section"]))
        if change == "value":
            node[key] = draw(_VALUES)
        elif change == "scale" and isinstance(node[key], int | float) and node[key] is not True:
            node[key] = node[key] * draw(st.sampled_from(_SCALES))
        elif change == "unit":
            stem = key
            for unit in sorted(_UNITS, key=len, reverse=True):
                if unit and key.endswith(unit):
                    stem = key[: -len(unit)]
                    break
            node[stem + draw(st.sampled_from(_UNITS))] = node.pop(key)
        elif change == "delete":
            del node[key]
        elif change == "extra":
            node[draw(st.sampled_from([key + "x", "extra", key.split("_")[0]]))] = 1.0
        elif change == "section":
            mutated[path[0]] = draw(st.sampled_from([None, 1, [], "text", {}]))
    if draw(st.integers(0, 19)) == 0:
        mutated = draw(st.sampled_from([None, [mutated], "geometry", 3]))
    return mutated


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzzed_configs_through_export_mjcf_exit_0_or_2(data, tmp_path, capsys):
    mutated = _mutate(THESIS, data.draw)
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(mutated))
    out = tmp_path / f"out{next(_examples)}"
    capsys.readouterr()
    status = cli.main(["export-mjcf", "--config", str(path), "--out", str(out)])
    printed = "".join(capsys.readouterr())
    assert status in (0, 2), f"exit status {status}\n{printed}"
    assert "Traceback" not in printed, printed
    if status == 0:
        assert json.loads((out / "summary.json").read_text())["mjcf"], "summary names the MJCF"
    else:
        assert printed.strip(), "exit 2 without a message"


def test_crank_inertia_below_its_mass_at_its_com_is_a_config_error(tmp_path, capsys):
    data = copy.deepcopy(THESIS)
    inertia = data["inertia"]
    at_com = inertia["crank_mass_kg"] * (inertia["crank_com_mm"] / 1e3) ** 2
    inertia["crank_inertia_kg_m2"] = at_com / 2
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(data))
    capsys.readouterr()
    status = cli.main(["export-mjcf", "--config", str(path), "--out", str(tmp_path / "out")])
    said = printed(capsys)
    assert status == 2, said
    for field in ("inertia.crank_inertia_kg_m2", "crank_mass_kg", "crank_com_mm"):
        assert field in said, f"the message names {field}: {said}"


# --- exit status 3 and --force --------------------------------------------------------------


def test_a_diverged_simulation_exits_3_and_force_runs_it_again(tmp_path, capsys):
    case = tmp_path / "cases" / "diverges.yaml"
    case.parent.mkdir()
    base = os.path.relpath(DEFAULT_CONFIG, case.parent)
    case.write_text(
        f"base: {base}\ntitle: diverges at once\n"
        "simulation: {duration_s: 0.4, divergence_error_deg: 1.0e-6}\n"
    )  # 0.4 s: the closed-loop program of tests/test_simulate_job.py and the golden run
    out = tmp_path / "run"
    argv = ["simulate", "--case", str(case), "--out", str(out)]
    assert cli.main(argv) == 3, "a diverged run exits 3"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["diverged"] is True, summary
    assert json.loads((out / "manifest.json").read_text())["status"] == "ok", "it finished"

    (out / "summary.json").write_text("{}")
    capsys.readouterr()
    assert cli.main(argv) == 2, "a finished run is not written over"
    said = printed(capsys)
    assert "--force" in said and str(out) in said, said
    assert json.loads((out / "summary.json").read_text()) == {}, "left as it was"

    assert cli.main([*argv, "--force"]) == 3, "forced: runs again"
    assert json.loads((out / "summary.json").read_text())["diverged"] is True


def test_a_resume_refuses_an_option_that_would_change_the_run(tmp_path, no_jobs, capsys):
    run, target = tmp_path / "run", ["--particles", "20", "--target", "0,0,-20,0,0,5"]
    argv = ["hexjax", "plan", *target, "--out", str(run)]
    with pytest.raises(KeyboardInterrupt), run_directory("plan", run, None, seed=0, argv=argv):
        raise KeyboardInterrupt
    (run / "config.yaml").write_text(DEFAULT_CONFIG.read_text())
    assert cli.main(["plan", "--resume", str(run), "--particles", "30", "--seed", "4"]) == 2
    said = printed(capsys)
    assert "--seed, --particles would change it" in said and "leave them out" in said, said
    for same in ([*target, "--resume", str(run)], ["--resume", str(run)]):  # the hint's, bare
        with pytest.raises(_ReachedJob):
            cli.main(["plan", *same])


@pytest.mark.parametrize("users", [None, "true"])
def test_device_memory_is_taken_on_demand_unless_the_user_chose(users, no_jobs, monkeypatch):
    """JAX's allocator takes 75 % of a GPU at its first transfer (0.8 s on an H100) unless
    told otherwise; the command line tells it, before any job, and keeps a user's choice."""
    if users is None:
        monkeypatch.delenv("XLA_PYTHON_CLIENT_PREALLOCATE", raising=False)
    else:
        monkeypatch.setenv("XLA_PYTHON_CLIENT_PREALLOCATE", users)
    with pytest.raises(_ReachedJob):
        cli.main(["workspace", "--samples", "100"])
    assert os.environ["XLA_PYTHON_CLIENT_PREALLOCATE"] == (users or "false")
