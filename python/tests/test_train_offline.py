"""The offline baselines from Python: ``mgail.train(method="bc" | ...)``
writes the same progress.csv (but the timing columns) as ``mgail train``,
returns the run's results without a discriminator, resumes, and refuses
the keywords of the GAIL family."""

from __future__ import annotations

import numpy as np
import pytest

import mgail

from test_train import cli, rows, write_toml

OFFLINE = dict(iterations=4, steps_per_iteration=20, eval_every=2, workers=1, config={"eval_episodes": 2, "checkpoint_every": 2})


@pytest.mark.parametrize("method", ["bc", "bc-all", "dwbc", "isw-bc", "demodice"])
def test_offline_run_as_the_cli(pendulum, tmp_path, method) -> None:
    seen = []
    result = mgail.train(method, "Pendulum-v1", pendulum["expert"], [pendulum["non_expert"]], out=tmp_path / "py", seed=1,
                         callback=seen.append, **OFFLINE)
    cli("train", "--method", method, "--env", "Pendulum-v1", "--expert", pendulum["expert"], "--non-expert", pendulum["non_expert"],
        "--seed", 1, "--iterations", 4, "--steps-per-iteration", 20, "--eval-every", 2,
        "--config", write_toml(tmp_path / "c.toml", {"workers": 1, **OFFLINE["config"]}), "--out", tmp_path / "cli")
    assert rows(tmp_path / "py") == rows(tmp_path / "cli")
    assert [r["iteration"] for r in seen] == [1, 2, 3, 4]
    assert result.progress["gradient_steps"][-1] == 80
    # The share of the policy loss's weight on D_N: none for BC, a share
    # for the others (row 0, before training, has none).
    share = result.progress["nonexpert_weight"]
    if method == "bc":
        assert np.isnan(share).all()
    else:
        assert np.isnan(share[0]) and ((share[1:] >= 0) & (share[1:] <= 1)).all(), share
    assert result.discriminator is None
    assert np.isfinite(result.final_return) and np.isfinite(result.total_return)
    assert result.policy.obs_dim == 3
    # The same call again resumes the finished run and changes nothing.
    again = mgail.train(method, "Pendulum-v1", pendulum["expert"], [pendulum["non_expert"]], out=tmp_path / "py", seed=1, **OFFLINE)
    assert rows(tmp_path / "py") == rows(tmp_path / "cli")
    assert again.final_return == result.final_return


def test_keywords_of_the_other_kind_are_refused(pendulum, tmp_path) -> None:
    args = ("Pendulum-v1", pendulum["expert"], [pendulum["non_expert"]])
    for keyword, value in [("lambda_", 0.1), ("eta", 0.2), ("samples_per_iteration", 100), ("clip_actions", True)]:
        with pytest.raises(ValueError, match=f"{keyword} does not apply to the offline method `dwbc`"):
            mgail.train("dwbc", *args, out=tmp_path / keyword, **{keyword: value})
    with pytest.raises(ValueError, match="steps_per_iteration does not apply to `m-gail`"):
        mgail.train("m-gail", *args, out=tmp_path / "m", steps_per_iteration=10)
    # A setting the method does not read: it would be recorded, and change
    # no number.
    for method, keyword, why in [
        ("gail", "lambda_", "GAIL: GAIL has no λ"),
        ("m-gail", "omega", "M-GAIL: ω is MM-GAIL's"),
        ("pu-gail", "omega", "PU-GAIL: ω is MM-GAIL's"),
        ("v-gail", "eta", "V-GAIL: η is PU-GAIL's"),
    ]:
        with pytest.raises(ValueError, match=f"^{keyword} does not apply to {why}$"):
            mgail.train(method, *args, out=tmp_path / f"{method}-{keyword}", **{keyword: 0.1})
        assert not (tmp_path / f"{method}-{keyword}").exists()
    # One path where a list of them is due says so.
    with pytest.raises(TypeError, match=r"non_expert: a list of paths, one per non-expert set, not a single path \(pass \["):
        mgail.train("dwbc", args[0], args[1], str(args[2][0]), out=tmp_path / "one")
    with pytest.raises(TypeError, match="non_expert: a list of paths"):
        mgail.train("dwbc", args[0], args[1], args[2][0], out=tmp_path / "one")
    assert not (tmp_path / "one").exists()
    # An invalid online setting leaves no run directory either.
    with pytest.raises(ValueError, match="method.eta"):
        mgail.train("pu-gail", *args, out=tmp_path / "pu-eta", eta=0.0)
    assert not (tmp_path / "pu-eta").exists()
    with pytest.raises(ValueError, match="`dwbc.disc_every` = 0"):
        mgail.train("dwbc", *args, out=tmp_path / "d", config={"dwbc": {"disc_every": 0}})
    with pytest.raises(ValueError, match="environment id"):
        mgail.train("bc", lambda: None, pendulum["expert"], out=tmp_path / "e")
    # Nothing was made for a refused call.
    assert not (tmp_path / "d").exists()
