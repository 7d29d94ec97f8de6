"""The run harness of goop train, train-shared and distill (goop.runs): the refusal to replace
outputs, the checks of their options, and the provenance every model's config ends with."""

import json
from types import SimpleNamespace

import pytest

from goop.cli import main
from goop.runs import PROVENANCE, Run, check_choice, check_integers, check_seed, check_seeds, goop_version


def test_run_refuses_existing_outputs_without_overwrite_and_names_the_file(tmp_path):
    outputs = [tmp_path / "m.zip", tmp_path / "m.json"]
    outputs[1].write_text("{}")
    with pytest.raises(ValueError, match=r"'.*m\.json' exists \(a trained model\); pass --overwrite .* --output"):
        Run("goop x", outputs, overwrite=False, threads=1, what="a trained model", instead="--output")
    Run("goop x", outputs, overwrite=True, threads=1, what="a trained model", instead="--output")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]  # a run writes nothing before it starts


@pytest.mark.parametrize("argv, existing", [
    (["train", "--output-folder", "{tmp}", "--others", "scripted:lane", "--timesteps", "64"], "ambulance_ppo_curve.csv"),
    (["train-shared", "--output", "{tmp}/cars.zip", "--others", "ambulance=scripted:lane", "--timesteps", "64"],
     "cars.json"),
    (["distill", "--output", "{tmp}/m.pt", "--checkpoint-folder", "{tmp}/ck"], "ck/round_1.json"),
])
def test_each_command_refuses_to_replace_any_of_its_outputs(tmp_path, capsys, argv, existing):
    path = tmp_path / existing
    path.parent.mkdir(exist_ok=True)
    path.write_text("shipped")
    assert main([a.format(tmp=tmp_path) for a in argv] + ["--quiet"]) == 2
    err = capsys.readouterr().err
    assert repr(str(path)) in err and "--overwrite" in err
    assert path.read_text() == "shipped" and len(list(tmp_path.rglob("*.*"))) == 1


def test_the_config_ends_with_the_provenance(tmp_path):
    import torch

    model = tmp_path / "out" / "m.zip"
    run = Run("goop train --seed 1", [model], overwrite=False, threads=1, what="a trained model", instead="--output")
    run.start()
    assert (tmp_path / "out").is_dir() and torch.get_num_threads() == 1
    config = run.write_config(model, {"seed": 1})
    assert json.loads((tmp_path / "out" / "m.json").read_text()) == config
    assert list(config) == ["seed", *PROVENANCE]
    assert config["command"] == "goop train --seed 1" and config["goop_version"] == goop_version()
    assert 0.0 <= config["train_wall_time"] <= run.elapsed()
    assert run.recorded({}, train_wall_time=2.5)["train_wall_time"] == 2.5  # a command's own measure


@pytest.mark.parametrize("check, words", [
    (lambda: check_integers(SimpleNamespace(n_envs=0), ["n_envs"]), ["--n-envs must be a positive integer", "got 0"]),
    (lambda: check_integers(SimpleNamespace(final_episodes=-1), ["final_episodes"], minimum=0),
     ["--final-episodes must be an integer >= 0", "got -1"]),
    (lambda: check_integers(SimpleNamespace(epochs=True), ["epochs"]), ["--epochs", "got True"]),
    (lambda: check_integers(SimpleNamespace(epochs=2.0), ["epochs"]), ["--epochs", "got 2.0"]),
    (lambda: check_choice("vec", "threads", ("batched", "dummy")), ["--vec must be one of ['batched', 'dummy']",
                                                                   "got 'threads'"]),
    (lambda: check_seed(10000), ["--seed", "0..9999", "got 10000"]),
    (lambda: check_seed(-1), ["--seed", "got -1"]),
    (lambda: check_seeds(9990, 20, "episodes"), ["--seed 9990 with 20 episodes", "10009", "held-out", "below 9981"]),
])
def test_a_bad_value_is_a_value_error_naming_the_flag_and_the_value(check, words):
    with pytest.raises(ValueError) as err:
        check()
    assert all(w in str(err.value) for w in words), str(err.value)


def test_good_values_pass():
    check_integers(SimpleNamespace(a=1, b=0), ["a"])
    check_integers(SimpleNamespace(a=1, b=0), ["b"], minimum=0)
    check_choice("vec", "dummy", ("batched", "dummy"))
    check_seed(9999)
    check_seeds(9980, 20, "episodes")


@pytest.mark.parametrize("command, printed", [
    ("train", "saved {m}.zip, {m}.json, {m}_curve.csv and {m}_curve.png\n"),  # goop.training.output_paths
    ("distill", "saved {m}.zip and {m}.json\n"),
])
def test_a_command_prints_what_it_saved(tmp_path, capsys, monkeypatch, command, printed):
    import goop.distillation
    import goop.training

    saved = lambda config: (tmp_path / "m.zip", {})  # noqa: E731 (the training itself is not the point)
    monkeypatch.setattr(goop.training, "train", saved)
    monkeypatch.setattr(goop.distillation, "distill", saved)
    assert main([command]) == 0
    assert capsys.readouterr().out == printed.format(m=tmp_path / "m")
