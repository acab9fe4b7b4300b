"""The step list of `cmoffset.steps.chain` (an event's steps in one kernel): parsing, and its errors."""

import pytest

from cmoffset.steps.chain import ChainError, CliStep, NotebookStep, parse_steps


def test_steps_in_order_with_their_parameters():
    argv = ["cli", "windows", "--log", "w.log", "--out", "w.csv", "::",
            "notebook", "01.ipynb", "out/01.ipynb", "01.log", "-p", "event_id", "C_2018-06-06",
            "-r", "config_json", '{"a": 1}', "::",
            "notebook", "02.ipynb", "out/02.ipynb", "02.log"]
    steps = parse_steps(argv)
    assert steps == [CliStep(["windows", "--log", "w.log", "--out", "w.csv"]),
                     NotebookStep("01.ipynb", "out/01.ipynb", "01.log",
                                  {"event_id": "C_2018-06-06", "config_json": '{"a": 1}'}),
                     NotebookStep("02.ipynb", "out/02.ipynb", "02.log", {})]
    # -p values stay strings (an event id, a path): papermill's CLI would read "1.0" as a float
    assert parse_steps(["notebook", "a", "b", "c", "-p", "n", "1.0"])[0].parameters == {"n": "1.0"}


def test_the_cli_step_runs_main_with_its_arguments_quoted():
    code = CliStep(["windows", "--out", "it's here.csv"]).code()
    assert "['windows', '--out', \"it's here.csv\"]" in code
    compile(code, "<cli step>", "exec")                       # valid Python, whatever the paths


@pytest.mark.parametrize(("argv", "expected"), [
    (["cli", "windows", "::"], "step 2 is empty"),
    (["::", "cli", "windows"], "step 1 is empty"),
    (["cli"], "'cli' needs the step's arguments"),
    (["notebook", "a.ipynb", "b.ipynb"], "'notebook' needs INPUT OUTPUT LOG"),
    (["notebook", "a", "b", "c", "-p", "name"], "parameters come as '-p NAME VALUE'"),
    (["notebook", "a", "b", "c", "-x", "name", "v"], "unknown option '-x'"),
    (["script", "x.py"], "unknown kind 'script'"),
])
def test_a_malformed_step_list_is_refused_naming_the_step(argv, expected):
    with pytest.raises(ChainError, match=expected):
        parse_steps(argv)
