"""One CLI vocabulary: every shared flag means the same, with the same default, everywhere.

The parser of every subcommand of ``shref`` is walked: each shared flag
(:func:`shref.cli.common.flags`) a command takes has the common definition's dest, default,
help and argparse options, and each command takes the flags stated in :data:`EXPECTED`
(written out here, independently of the parsers). Then the shared checks, negative frames
(``--frame -x,y,z``), the deprecated spellings and the folder rule are tried through
``shref.cli.main`` as a user would.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from shref.cli import build_parser, main
from shref.cli.common import check_flags, flags, join_dash_values

MAP = {"project", "fit", "diagnose", "render", "report", "recommend", "sweep"}
MEASURE = {"render", "report", "recommend", "sweep"}
DECIDE = {"report", "recommend", "sweep"}
GI = {"render", "transfer", "report", "recommend", "sweep"}

#: shared flag -> the commands that must take it
EXPECTED = {
    **{name: MAP for name in ("layout", "force-layout", "rows", "frame", "rotate",
                              "colour-space", "nonfinite", "negative")},
    "orders": MEASURE, "spp": DECIDE, "resolution": MEASURE, "no-cache": MEASURE,
    "estimator": MEASURE, "max-spp": DECIDE, "time-budget": DECIDE,
    "window": {"project", "report", "recommend", "sweep"},
    "seed": {"project", "render", "transfer", "report", "recommend", "sweep"},
    "no-progress": {"render", "report", "recommend", "sweep", "gate", "bench"},
    "models": DECIDE, "tolerance": DECIDE, "occlusion": DECIDE, "reference": DECIDE,
    "metric": {"recommend", "sweep"},
    "bounces": GI, "albedo": GI, "gi": {"render", "transfer", "sweep"},
}

#: (command, option) -> why it is that command's own, not the shared flag of that name
OWN = {("render", "--spp"): "a render decides nothing: a number (default 256), not "
                            "the measuring commands' N|auto"}

#: command -> old spellings it still accepts (README, "Renamed options")
DEPRECATED = {
    "recommend": {"--max-order", "--gi-max-depth"},
    "render": {"--gi-max-depth"}, "report": {"--gi-max-depth"}, "sweep": {"--gi-max-depth"},
    "export": {"--frame"},
}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    [sub] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


COMMANDS = _subparsers()


def _is_deprecated(action: argparse.Action) -> bool:
    return type(action).__name__ == "_DeprecatedOption"


def test_every_shared_flag_is_expected_somewhere():
    assert set(EXPECTED) == set(flags())


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_shared_flags_have_the_common_definition(command):
    table = {f.option: f for f in flags().values()}
    seen = set()
    for action in COMMANDS[command]._actions:
        if _is_deprecated(action):
            continue
        for option in action.option_strings:
            flag = table.get(option)
            if flag is None or (command, option) in OWN:
                continue
            seen.add(flag.name)
            assert action.option_strings == [flag.option], (command, option)
            assert (action.dest, action.default, action.help) == \
                (flag.dest, flag.default, flag.argparse_help), (command, option)
            for key in ("type", "choices", "metavar"):
                if key in flag.kwargs:
                    assert getattr(action, key) == flag.kwargs[key], (command, option, key)
            if flag.kwargs.get("action") == "store_true":
                assert isinstance(action, argparse._StoreTrueAction), (command, option)
    assert seen == {name for name, commands in EXPECTED.items() if command in commands}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_help_is_printed(command, capsys):
    """``shref COMMAND --help`` formats every option's help (argparse %-formats it)."""
    assert _run([command, "--help"]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: shref {command}")
    for action in COMMANDS[command]._actions:
        if action.help not in (None, argparse.SUPPRESS) and action.option_strings:
            assert action.option_strings[-1] in text, (command, action.option_strings)
    assert "5 % is 0.05" in text or command not in DECIDE


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_deprecated_spellings_are_hidden_and_only_where_they_were(command):
    actions = [a for a in COMMANDS[command]._actions if _is_deprecated(a)]
    assert {o for a in actions for o in a.option_strings} == DEPRECATED.get(command, set())
    assert all(a.help == argparse.SUPPRESS for a in actions)


def _parse(argv: list[str]) -> argparse.Namespace:
    args = build_parser().parse_args(argv)
    check_flags(args)
    return args


@pytest.mark.parametrize("old, new", [
    (["recommend", "--envmap", "m.exr", "--max-order", "3"],
     ["recommend", "--envmap", "m.exr", "--orders", "0-3"]),
    (["report", "--gi-max-depth", "3"], ["report", "--bounces", "1"]),
    (["render", "sphere", "--envmap", "m.exr", "-o", "x", "--gi-max-depth", "6"],
     ["render", "sphere", "--envmap", "m.exr", "-o", "x", "--bounces", "4"]),
    (["export", "c.json", "--format", "glsl", "--frame", "threejs"],
     ["export", "c.json", "--format", "glsl", "--normal-frame", "threejs"]),
])
def test_an_old_spelling_means_the_new_one_with_a_warning(old, new, capsys):
    assert vars(_parse(old)) == vars(_parse(new))
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith(f"shref: warning: {old[-2]} is deprecated") and "write --" in line


def test_an_old_spelling_without_a_new_one_is_refused(capsys):
    with pytest.raises(SystemExit) as info:
        _parse(["report", "--gi-max-depth", "1"])
    assert info.value.code == 2
    assert "--bounces N-2" in capsys.readouterr().err


def test_defaults_are_the_measurement_defaults():
    """A bare command measures what RunSettings() measures (the report's defaults)."""
    from shref.measure import RunSettings

    base = RunSettings()
    for argv in (["report"], ["recommend", "--envmap", "m.exr"], ["sweep", "m.exr", "-o", "x"]):
        args = _parse(argv)
        assert (tuple(args.orders), args.spp, args.resolution, args.window, args.seed) == \
            (base.orders, base.spp, base.resolution, base.window, base.seed), argv
        from shref.cli.common import occlusion_fields

        fields = occlusion_fields(args)
        assert (fields["gi_max_depth"], fields["gi_albedo"]) == \
            (base.gi_max_depth, base.gi_albedo), argv
    render = _parse(["render", "sphere", "--envmap", "m.exr", "-o", "x"])
    assert (tuple(render.orders), render.resolution, render.estimator) == \
        (base.orders, base.resolution, base.estimator)
    from shref.cli.render import FIXED_SPP

    assert render.spp == FIXED_SPP  # a render decides nothing: a number, not auto
    assert _parse(["render", "sphere", "--envmap", "m.exr", "-o", "x", "--resolution",
                   "scene"]).resolution is None  # the scene file's own film


def _run(argv):
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("command", sorted(DECIDE))
@pytest.mark.parametrize("value, message", [
    ("5", "--tolerance 5 is above 1: rel_rmse is a fraction of the reference, so 5 % is 0.05"),
    ("0", "--tolerance must be positive"),
    ("nan", "--tolerance must be positive"),
])
def test_tolerance_is_a_fraction_everywhere(command, value, message, tmp_path, capsys):
    argv = {"report": ["report", "-o", str(tmp_path / "out")],
            "recommend": ["recommend", "--envmap", "builtin:constant", "-o",
                          str(tmp_path / "out")],
            "sweep": ["sweep", "builtin:constant", "-o", str(tmp_path / "out")]}[command]
    assert _run([*argv, "--tolerance", value]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line == f"shref: error: {message}" or line.startswith(f"shref: error: {message}")
    assert not (tmp_path / "out").exists()


def test_a_delta_e_tolerance_is_in_delta_e():
    assert _parse(["recommend", "--envmap", "m.exr", "--metric", "delta_e", "--tolerance",
                   "2"]).tolerance == 2.0
    with pytest.raises(Exception, match="5 % is 0.05"):
        _parse(["recommend", "--envmap", "m.exr", "--metric", "p99_rel", "--tolerance", "2"])


@pytest.mark.parametrize("command", sorted(MEASURE))
@pytest.mark.parametrize("option, value, message", [
    ("--spp", "0", "--spp must be >= 1, got 0"),
    ("--resolution", "big", "--resolution: resolution 'big' not understood"),
    ("--orders", "4-2", "--orders: orders '4-2' not understood"),
    ("--seed", "-1", "--seed must be in [0, "),
])
def test_shared_checks_refuse_before_any_work(command, option, value, message, tmp_path,
                                              capsys):
    argv = {"render": ["render", "sphere", "--envmap", "builtin:constant"],
            "report": ["report"],
            "recommend": ["recommend", "--envmap", "builtin:constant"],
            "sweep": ["sweep", "builtin:constant"]}[command]
    assert _run([*argv, "-o", str(tmp_path / "out"), option, value]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith(f"shref: error: {message}"), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", sorted(MAP))
def test_values_that_begin_with_a_dash(command):
    """``--frame -x,y,z`` and ``--rotate -90`` as separate words, in every map reader."""
    argv = {"project": ["project", "m.exr", "--order", "1", "-o", "x"],
            "fit": ["fit", "m.exr", "--model", "zh3"],
            "diagnose": ["diagnose", "c.json", "--envmap", "m.exr"],
            "render": ["render", "sphere", "--envmap", "m.exr", "-o", "x"],
            "report": ["report"], "recommend": ["recommend", "--envmap", "m.exr"],
            "sweep": ["sweep", "m.exr", "-o", "x"]}[command]
    args = _parse([*argv, "--frame", "-x,y,-z", "--rotate", "-90"])
    assert (args.frame, args.rotate) == ("-x,y,-z", -90.0)
    assert vars(args) == vars(_parse([*argv, "--frame=-x,y,-z", "--rotate=-90"]))


def test_a_forgotten_value_is_still_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        _parse(["project", "m.exr", "--order", "1", "-o", "x", "--frame", "--rotate", "5"])
    assert info.value.code == 2 and "--frame: expected one argument" in capsys.readouterr().err


def test_join_dash_values():
    known = {"-o": None, "--frame": None}
    assert join_dash_values(["--frame", "-x,y,z", "-o", "a"], frozenset({"--frame"}), known) \
        == ["--frame=-x,y,z", "-o", "a"]
    assert join_dash_values(["--frame", "-o", "a"], frozenset({"--frame"}), known) == \
        ["--frame", "-o", "a"]  # a known option is never a value
    assert join_dash_values(["--", "--frame", "-x,y,z"], frozenset({"--frame"}), known) == \
        ["--", "--frame", "-x,y,z"]


def test_a_negative_frame_reads_the_map_in_that_frame(tmp_path, capsys):
    """Through the CLI: ``--frame -x,y,-z`` gives what ``--frame=-x,y,-z`` gives, and not
    what the identity gives (the frame is applied)."""
    from shref.envmap import load_envmap

    load_envmap("builtin:polynomial").to_latlong().save(tmp_path / "m.exr")
    out = {}
    for name, extra in (("spaced", ["--frame", "-x,y,-z"]), ("joined", ["--frame=-x,y,-z"]),
                        ("identity", [])):
        assert main(["project", str(tmp_path / "m.exr"), "--order", "2", *extra, "-o",
                     str(tmp_path / f"{name}.json")]) == 0
        out[name] = np.array(json.loads((tmp_path / f"{name}.json").read_text())
                             ["coefficients"])
    np.testing.assert_array_equal(out["spaced"], out["joined"])
    assert np.abs(out["spaced"] - out["identity"]).max() > 1e-3


def test_recommend_reads_a_folder_as_the_sweep_does(tmp_path, monkeypatch, llvm_variant):
    """Recursive, six cube faces one map (shref.envmap.expand_maps), not a flat listing
    with each face a map."""
    from shref.envmap import expand_maps, load_envmap
    from shref.envmap.imageio import write_exr

    monkeypatch.setenv("SHREF_CACHE_DIR", str(tmp_path / "cache"))
    lib = tmp_path / "lib"
    load_envmap("builtin:constant").to_latlong().save(lib / "a.exr")
    load_envmap("builtin:polynomial").to_latlong().save(lib / "sub" / "b.exr")
    for face in ("px", "nx", "py", "ny", "pz", "nz"):
        write_exr(lib / f"sky_{face}.exr", np.full((8, 8, 3), 0.5, np.float32))
    out = tmp_path / "out"
    assert main(["recommend", "--envmap", str(lib), "--tolerance", "1", "--orders", "0",
                 "--spp", "2", "--resolution", "8x8", "--models", "none", "--occlusion",
                 "none", "-o", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "recommend.json").read_text())
    maps = [a["envmap"] for a in doc["answers"]]
    assert maps == expand_maps([str(lib)])
    assert maps == [str(lib / "a.exr"), str(lib / "sky_{face}.exr"), str(lib / "sub" / "b.exr")]
