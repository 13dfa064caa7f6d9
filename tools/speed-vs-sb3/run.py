#!/usr/bin/env python3
"""mgail's TRPO training speed next to Stable-Baselines3 + sb3-contrib's TRPO.

Same workload in both: Hopper-v5, K = 1000 transitions per iteration,
2x100 tanh policy and value networks, state-independent log-std, gamma
0.995, GAE lambda 0.97, KL bound 0.01, CG damping 0.1 (10 CG steps), line
search 10 trials halving the step, value fit Adam 3e-4, 3 epochs of
minibatches of 128, no evaluation during training.

Variants (each run in a fresh process):
  sb3-1thread    SB3 with torch.set_num_threads(1)
  sb3-default    SB3 at torch's default thread count
  mgail-1worker  mgail expert train, workers = update_threads = 1
  mgail-2workers mgail expert train, workers = update_threads = 2

The script sets up its own virtual environment (.deps/sb3-venv) with the
pinned requirements.txt, then re-executes itself inside it. See README.md.
"""
import argparse
import hashlib
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
VENV = REPO / ".deps" / "sb3-venv"
REQS = HERE / "requirements.txt"
STAMP = VENV / ".speed-vs-sb3-requirements.sha256"
DEFAULT_MGAIL = REPO / "target" / "release" / "mgail"
GRID_PID_FILE = REPO / "runs" / "reproduction.pid"

ENV_ID = "Hopper-v5"
K = 1000  # transitions per iteration

# The shared workload, in one place. mgail's TOML and SB3's keyword
# arguments below are both derived from it.
WORKLOAD = {
    "env_id": ENV_ID,
    "samples_per_iteration": K,
    "hidden": [100, 100],
    "init_log_std": 0.0,
    "gamma": 0.995,
    "gae_lambda": 0.97,
    "standardize_advantages": True,
    "max_kl": 0.01,
    "cg_damping": 0.1,
    "cg_iters": 10,
    "line_search_steps": 10,
    "line_search_shrink": 0.5,
    "value_lr": 3e-4,
    "value_adam_eps": 1e-8,
    "value_l2": 1e-3,
    "value_epochs": 3,
    "value_minibatch": 128,
}

VARIANTS = ["sb3-1thread", "sb3-default", "mgail-1worker", "mgail-2workers"]
PAIRINGS = [
    ("mgail-1worker", "sb3-1thread"),
    ("mgail-2workers", "sb3-default"),
    ("mgail-2workers", "sb3-1thread"),
    ("mgail-1worker", "sb3-default"),
]


# --------------------------------------------------------------------------
# Setup: the virtual environment


def venv_python():
    return VENV / "bin" / "python"


def in_venv():
    try:
        return Path(sys.prefix).resolve() == VENV.resolve()
    except OSError:
        return False


def ensure_venv():
    """Creates the venv and installs requirements.txt unless the stamp says
    this exact file is already installed. Returns the seconds it took (0 if
    nothing was to do)."""
    want = hashlib.sha256(REQS.read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text().strip() == want and venv_python().exists():
        return 0.0
    if sys.version_info[:2] != (3, 11):
        print(f"[setup] warning: requirements.txt is pinned for Python 3.11, this is {platform.python_version()}", flush=True)
    t0 = time.monotonic()
    if not venv_python().exists():
        print(f"[setup] creating {VENV}", flush=True)
        VENV.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    pip = [str(venv_python()), "-m", "pip", "--disable-pip-version-check"]
    print("[setup] pip install -r requirements.txt (torch brings several GB of CUDA wheels: minutes)", flush=True)
    subprocess.run(pip + ["install", "-r", str(REQS)], check=True)
    STAMP.write_text(want + "\n")
    took = time.monotonic() - t0
    print(f"[setup] done in {took:.0f} s", flush=True)
    return took


# --------------------------------------------------------------------------
# One SB3 measurement (runs in its own process inside the venv)


def sb3_worker(threads, samples, seed):
    """Builds sb3-contrib's TRPO for the workload, times model.learn() only,
    and prints one JSON line."""
    if threads == "1":
        os.environ.update({"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    import torch

    if threads == "1":
        torch.set_num_threads(1)
    import gymnasium as gym
    from sb3_contrib import TRPO

    w = WORKLOAD
    env = gym.make(w["env_id"])
    policy_kwargs = dict(
        net_arch=dict(pi=list(w["hidden"]), vf=list(w["hidden"])),
        activation_fn=torch.nn.Tanh,
        log_std_init=w["init_log_std"],
        # PyTorch's default init (mgail: PyTorch-style with the output layer
        # scaled by 0.1) instead of SB3's orthogonal init.
        ortho_init=False,
        optimizer_class=torch.optim.Adam,
        # SB3 sets eps = 1e-5 for Adam unless told; mgail uses 1e-8. The
        # optimizer only ever sees value-loss gradients in TRPO (the policy
        # grads are taken with autograd.grad), so weight_decay is the value
        # function's L2 term, as in mgail (PyTorch's weight_decay semantics).
        optimizer_kwargs=dict(eps=w["value_adam_eps"], weight_decay=w["value_l2"]),
    )
    model = TRPO(
        "MlpPolicy",
        env,
        learning_rate=w["value_lr"],
        n_steps=w["samples_per_iteration"],
        batch_size=w["value_minibatch"],
        gamma=w["gamma"],
        gae_lambda=w["gae_lambda"],
        cg_max_steps=w["cg_iters"],
        cg_damping=w["cg_damping"],
        line_search_shrinking_factor=w["line_search_shrink"],
        line_search_max_iter=w["line_search_steps"],
        n_critic_updates=w["value_epochs"],
        normalize_advantage=w["standardize_advantages"],
        target_kl=w["max_kl"],
        sub_sampling_factor=1,
        use_sde=False,
        policy_kwargs=policy_kwargs,
        verbose=0,
        seed=seed,
        device="cpu",
    )
    torch_threads = torch.get_num_threads()
    t0 = time.perf_counter()
    model.learn(total_timesteps=samples, progress_bar=False)
    seconds = time.perf_counter() - t0

    pol = model.policy
    opt_group = pol.optimizer.param_groups[0]
    monitor = model.get_env().envs[0]
    episode_rewards = monitor.get_episode_rewards() if hasattr(monitor, "get_episode_rewards") else []
    resolved = {
        "env_id": model.get_env().envs[0].unwrapped.spec.id,
        "n_envs": model.n_envs,
        "n_steps": model.n_steps,
        "batch_size": model.batch_size,
        "gamma": model.gamma,
        "gae_lambda": model.gae_lambda,
        "target_kl": model.target_kl,
        "cg_damping": model.cg_damping,
        "cg_max_steps": model.cg_max_steps,
        "line_search_shrinking_factor": model.line_search_shrinking_factor,
        "line_search_max_iter": model.line_search_max_iter,
        "n_critic_updates": model.n_critic_updates,
        "normalize_advantage": model.normalize_advantage,
        "sub_sampling_factor": model.sub_sampling_factor,
        "learning_rate": opt_group["lr"],
        "adam_eps": opt_group["eps"],
        "adam_betas": list(opt_group["betas"]),
        "weight_decay": opt_group["weight_decay"],
        "net_arch": pol.net_arch,
        "activation_fn": pol.activation_fn.__name__,
        "ortho_init": pol.ortho_init,
        "log_std_shape": list(pol.log_std.shape),
        # A bare parameter, not a function of the observation.
        "log_std_is_parameter": isinstance(pol.log_std, torch.nn.Parameter),
        "use_sde": model.use_sde,
        "device": str(model.device),
    }
    out = {
        "seconds": seconds,
        "samples": int(model.num_timesteps),
        "iterations": int(model._n_updates),
        "torch_threads": torch_threads,
        "episodes": len(episode_rewards),
        "mean_return_last10": (sum(episode_rewards[-10:]) / len(episode_rewards[-10:])) if episode_rewards else None,
        "resolved": resolved,
    }
    print("SB3RESULT " + json.dumps(out), flush=True)


def run_sb3(threads, samples, seed):
    cmd = [sys.executable, str(Path(__file__).resolve()), "--_sb3-worker", threads, "--samples", str(samples), "--seed", str(seed)]
    env = dict(os.environ)
    if threads == "default":
        # torch's own default, whatever the caller's shell says.
        for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            env.pop(k, None)
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    process_seconds = time.monotonic() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"SB3 run failed ({' '.join(cmd)})")
    line = next(l for l in proc.stdout.splitlines() if l.startswith("SB3RESULT "))
    r = json.loads(line[len("SB3RESULT "):])
    r["process_seconds"] = process_seconds
    r["samples_per_sec"] = r["samples"] / r["seconds"]
    r["timing"] = "model.learn() wall time (perf_counter in the process)"
    return r


SB3_EXPECTED = {
    "env_id": WORKLOAD["env_id"],
    "n_envs": 1,
    "n_steps": WORKLOAD["samples_per_iteration"],
    "batch_size": WORKLOAD["value_minibatch"],
    "gamma": WORKLOAD["gamma"],
    "gae_lambda": WORKLOAD["gae_lambda"],
    "target_kl": WORKLOAD["max_kl"],
    "cg_damping": WORKLOAD["cg_damping"],
    "cg_max_steps": WORKLOAD["cg_iters"],
    "line_search_shrinking_factor": WORKLOAD["line_search_shrink"],
    "line_search_max_iter": WORKLOAD["line_search_steps"],
    "n_critic_updates": WORKLOAD["value_epochs"],
    "normalize_advantage": WORKLOAD["standardize_advantages"],
    "sub_sampling_factor": 1,
    "learning_rate": WORKLOAD["value_lr"],
    "adam_eps": WORKLOAD["value_adam_eps"],
    "adam_betas": [0.9, 0.999],
    "weight_decay": WORKLOAD["value_l2"],
    "net_arch": {"pi": WORKLOAD["hidden"], "vf": WORKLOAD["hidden"]},
    "activation_fn": "Tanh",
    "use_sde": False,
    "log_std_is_parameter": True,
    "log_std_shape": [3],
}


# --------------------------------------------------------------------------
# One mgail measurement


def mgail_config(iterations, workers, seed):
    """The ExpertConfig as a dict: every field written out, so that no
    default of the binary decides the workload."""
    w = WORKLOAD
    return {
        "env_id": w["env_id"],
        "seed": seed,
        "iterations": iterations,
        "samples_per_iteration": w["samples_per_iteration"],
        "workers": workers,
        "update_threads": workers,
        # Evaluation only where mgail forces it (the initial policy and the
        # last iteration), with as few episodes as allowed; checkpoints only
        # at the end (checkpoint_every must be >= 1, the last iteration
        # always checkpoints).
        "eval_every": 0,
        "eval_episodes": 1,
        "checkpoint_every": 1_000_000_000,
        "policy": {"hidden": list(w["hidden"]), "init_log_std": w["init_log_std"]},
        "value": {
            "hidden": list(w["hidden"]),
            "epochs": w["value_epochs"],
            "minibatch": w["value_minibatch"],
            "adam": {"lr": w["value_lr"], "beta1": 0.9, "beta2": 0.999, "eps": w["value_adam_eps"], "l2": w["value_l2"]},
        },
        "gae": {"gamma": w["gamma"], "lambda": w["gae_lambda"], "standardize": w["standardize_advantages"]},
        "trpo": {
            "max_kl": w["max_kl"],
            "cg_damping": w["cg_damping"],
            "cg_iters": w["cg_iters"],
            "line_search_steps": w["line_search_steps"],
            "line_search_shrink": w["line_search_shrink"],
            "entropy_coef": 0.0,
            "fisher_fraction": 1.0,
        },
    }


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(d, prefix=""):
    """A small TOML writer for nested dicts of scalars and lists."""
    lines = [f"{k} = {toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            scalars = {a: b for a, b in v.items() if not isinstance(b, dict)}
            lines.append("")
            lines.append(f"[{name}]")
            lines.extend(f"{a} = {toml_value(b)}" for a, b in scalars.items())
            nested = {a: b for a, b in v.items() if isinstance(b, dict)}
            if nested:
                lines.append(to_toml(nested, prefix=name + "."))
    return "\n".join(lines) + "\n"


def compare(expected, actual, path=""):
    """Mismatches between `expected` and `actual` (only keys of `expected`)."""
    bad = []
    for k, want in expected.items():
        where = f"{path}{k}"
        if k not in actual:
            bad.append(f"{where}: missing (want {want!r})")
            continue
        got = actual[k]
        if isinstance(want, dict) and isinstance(got, dict):
            bad.extend(compare(want, got, where + "."))
        elif isinstance(want, float) or isinstance(got, float):
            if not (isinstance(got, (int, float)) and not isinstance(got, bool) and math.isclose(float(got), float(want), rel_tol=1e-9, abs_tol=1e-12)):
                bad.append(f"{where}: {got!r} != {want!r}")
        elif isinstance(want, (list, tuple)):
            if list(got) != list(want):
                bad.append(f"{where}: {got!r} != {want!r}")
        elif got != want:
            bad.append(f"{where}: {got!r} != {want!r}")
    return bad


def run_mgail(binary, workers, iterations, seed, keep_dir):
    import tomllib

    tmp = Path(tempfile.mkdtemp(prefix=f"speed-vs-sb3-mgail{workers}-"))
    try:
        expected = mgail_config(iterations, workers, seed)
        cfg_path = tmp / "config.in.toml"
        cfg_path.write_text(to_toml(expected))
        out = tmp / "run"
        cmd = [
            str(binary), "expert", "train",
            "--env", ENV_ID,
            "--seed", str(seed),
            "--iterations", str(iterations),
            "--samples-per-iteration", str(K),
            "--workers", str(workers),
            "--config", str(cfg_path),
            "--out", str(out),
        ]
        t0 = time.monotonic()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        process_seconds = time.monotonic() - t0
        if proc.returncode != 0:
            sys.stderr.write(proc.stdout + proc.stderr)
            raise SystemExit(f"mgail run failed: {' '.join(cmd)}")
        resolved_text = (out / "config.toml").read_text()
        resolved = tomllib.loads(resolved_text)
        mismatches = compare(expected, resolved)
        rows = []
        with open(out / "progress.csv") as f:
            header = f.readline().strip().split(",")
            for line in f:
                if line.strip():
                    rows.append(dict(zip(header, line.strip().split(","))))
        if len(rows) != iterations:
            raise SystemExit(f"mgail wrote {len(rows)} progress rows, expected {iterations}")
        samples = int(rows[-1]["total_samples"])
        # Each row's samples_per_sec is K / (time of that iteration's
        # collection + update), evaluation and checkpoints excluded.
        iter_seconds = sum(K / float(r["samples_per_sec"]) for r in rows)
        mean_return = rows[-1].get("mean_return") or None
        meta = {}
        if (out / "meta.json").exists():
            meta = json.loads((out / "meta.json").read_text())
        return {
            "seconds": iter_seconds,
            "samples": samples,
            "iterations": len(rows),
            "samples_per_sec": samples / iter_seconds,
            "timing": "sum over progress.csv rows of K / samples_per_sec (collection + update of every iteration)",
            "process_seconds": process_seconds,
            "process_samples_per_sec": samples / process_seconds,
            "progress_wall_sec_last_row": float(rows[-1]["wall_sec"]),
            "episodes": sum(int(r["episodes"]) for r in rows),
            "mean_return_last10": float(mean_return) if mean_return else None,
            "workers": workers,
            "update_threads": workers,
            "config_mismatches": mismatches,
            "resolved_config_toml": resolved_text,
            "meta": meta,
            "command": cmd,
        }
    finally:
        if keep_dir:
            print(f"  (kept {tmp})")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------
# Machine description


def cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def grid_state():
    """Whether the reproduction grid is running, paused or absent (read-only)."""
    try:
        pid = int(GRID_PID_FILE.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return "no pid file"
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return f"pid {pid} not running"
    state = stat.rsplit(")", 1)[1].split()[0]
    return f"pid {pid} " + ("paused (stopped)" if state in ("T", "t") else f"running (state {state})")


def loadavg():
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def machine(binary):
    from importlib import metadata

    def ver(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None

    try:
        mgail_version = subprocess.run([str(binary), "--version"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        mgail_version = None
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "python": platform.python_version(),
        "torch": ver("torch"),
        "stable_baselines3": ver("stable-baselines3"),
        "sb3_contrib": ver("sb3-contrib"),
        "gymnasium": ver("gymnasium"),
        "mujoco": ver("mujoco"),
        "numpy": ver("numpy"),
        "mgail": mgail_version,
        "mgail_binary": str(binary),
        "grid": grid_state(),
        "loadavg_start": loadavg(),
    }


# --------------------------------------------------------------------------
# Orchestration


def describe(variant):
    return {
        "sb3-1thread": "SB3 TRPO, torch.set_num_threads(1), 1 env",
        "sb3-default": "SB3 TRPO, torch default threads, 1 env",
        "mgail-1worker": "mgail, workers = 1 (1 env), update_threads = 1",
        "mgail-2workers": "mgail, workers = 2 (2 envs), update_threads = 2",
    }[variant]


def measure(args):
    binary = Path(args.mgail).resolve()
    if not binary.exists():
        raise SystemExit(f"mgail binary not found: {binary} (build it with cargo build --release, or pass --mgail)")
    iterations = max(1, math.ceil(args.samples / K))
    samples = iterations * K
    if samples != args.samples:
        print(f"note: --samples {args.samples} rounded up to {samples} (whole iterations of K = {K})")
    mach = machine(binary)
    print(f"machine: {mach['cpu']}, {mach['cores']} cores; python {mach['python']}, torch {mach['torch']}, "
          f"SB3 {mach['stable_baselines3']}, sb3-contrib {mach['sb3_contrib']}, gymnasium {mach['gymnasium']}, "
          f"mujoco {mach['mujoco']}; {mach['mgail']}")
    print(f"grid: {mach['grid']}; load average {mach['loadavg_start']}")
    print(f"workload: {ENV_ID}, {samples} samples = {iterations} iterations of K = {K}, seed {args.seed}, "
          f"{args.rounds} round(s), variants interleaved (order reversed every other round)")

    results = {v: [] for v in VARIANTS}
    printed_config = set()
    for r in range(args.rounds):
        order = VARIANTS if r % 2 == 0 else list(reversed(VARIANTS))
        for v in order:
            print(f"[round {r + 1}/{args.rounds}] {v} ...", end=" ", flush=True)
            if v.startswith("sb3"):
                res = run_sb3("1" if v == "sb3-1thread" else "default", samples, args.seed)
                mism = compare(SB3_EXPECTED, res["resolved"])
                res["config_mismatches"] = mism
                extra = f"(torch threads {res['torch_threads']}, {res['iterations']} updates, {res['episodes']} episodes)"
            else:
                res = run_mgail(binary, 1 if v == "mgail-1worker" else 2, iterations, args.seed, args.keep)
                mism = res["config_mismatches"]
                extra = (f"(process wall {res['process_samples_per_sec']:.0f} samples/s, {res['iterations']} iterations, "
                         f"{res['episodes']} episodes)")
            if res["samples"] != samples:
                raise SystemExit(f"{v}: trained on {res['samples']} samples, expected {samples}")
            print(f"{res['samples_per_sec']:.0f} samples/s {extra}; config {'OK' if not mism else 'MISMATCH'}", flush=True)
            family = v.split("-")[0]
            if family not in printed_config:
                printed_config.add(family)
                if family == "mgail":
                    print("  resolved mgail config (out/config.toml; the other worker count differs only in workers/update_threads,"
                          " and every run is compared field by field):")
                    print("    " + res["resolved_config_toml"].strip().replace("\n", "\n    "))
                else:
                    print("  resolved SB3 settings: " + json.dumps(res["resolved"]))
            for m in mism:
                print(f"  config mismatch: {m}")
            results[v].append(res)

    summary = {}
    for v in VARIANTS:
        rates = [x["samples_per_sec"] for x in results[v]]
        summary[v] = {"best": max(rates), "median": statistics.median(rates), "all": rates}
    pairings = []
    for a, b in PAIRINGS:
        pairings.append({
            "mgail": a,
            "sb3": b,
            "ratio_best": summary[a]["best"] / summary[b]["best"],
            "ratio_median": summary[a]["median"] / summary[b]["median"],
        })
    mach["loadavg_end"] = loadavg()

    print()
    print(f"{ENV_ID}, {samples} samples per run, K = {K}, {args.rounds} round(s); "
          f"load average {mach['loadavg_start']} -> {mach['loadavg_end']}; grid: {grid_state()}")
    print("timing: SB3 = wall time of model.learn(); mgail = sum of per-iteration times from progress.csv "
          "(K / samples_per_sec of each row: collection + update; evaluation, checkpoints and start-up excluded)")
    def setting(v):
        if v == "sb3-default":
            return describe(v).replace("default threads", f"default threads ({results[v][0]['torch_threads']})")
        return describe(v)

    w = max(len(setting(v)) for v in VARIANTS)
    print(f"{'variant':<16} {'setting':<{w}} {'best samples/s':>15} {'median':>10} {'runs':>5}")
    for v in VARIANTS:
        print(f"{v:<16} {setting(v):<{w}} {summary[v]['best']:>15.0f} {summary[v]['median']:>10.0f} {len(results[v]):>5}")
    print()
    print(f"{'ratio mgail / SB3':<36} {'best':>8} {'median':>8}")
    for p in pairings:
        print(f"{p['mgail'] + ' / ' + p['sb3']:<36} {p['ratio_best']:>7.2f}x {p['ratio_median']:>7.2f}x")
    mg = [x for v in VARIANTS if v.startswith("mgail") for x in results[v]]
    if mg:
        print("(mgail by process wall time, start-up and the two forced 1-episode evaluations included: "
              + ", ".join(f"{v} best {max(x['process_samples_per_sec'] for x in results[v]):.0f}" for v in VARIANTS if v.startswith("mgail"))
              + " samples/s)")
    print("(mgail overlaps each value fit with the next collection on a second thread, also with 1 worker)")
    if args.rounds == 1:
        print("(one round: best = median = the single run; use --rounds 3 or more for a measurement)")

    if args.out:
        doc = {
            "machine": mach,
            "workload": {**WORKLOAD, "samples": samples, "iterations": iterations, "seed": args.seed, "rounds": args.rounds},
            "timing": {
                "sb3": "wall time of model.learn(total_timesteps=samples), imports and model construction excluded",
                "mgail": "sum over progress.csv rows of K / samples_per_sec (collection + update per iteration)",
            },
            "variants": {v: {"setting": describe(v), **summary[v], "runs": results[v]} for v in VARIANTS},
            "pairings": pairings,
        }
        Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
        print(f"wrote {args.out}")


def parse_args(argv):
    p = argparse.ArgumentParser(description="mgail TRPO training speed vs Stable-Baselines3 + sb3-contrib TRPO")
    p.add_argument("--samples", type=int, default=50_000, help="training samples per run (rounded up to whole iterations of 1000)")
    p.add_argument("--rounds", type=int, default=1, help="rounds; variants are interleaved round by round")
    p.add_argument("--mgail", default=str(DEFAULT_MGAIL), help="mgail binary (default: target/release/mgail)")
    p.add_argument("--seed", type=int, default=0, help="seed of both trainers")
    p.add_argument("--out", help="also write the results as JSON to this file")
    p.add_argument("--setup-only", action="store_true", help="create/update the venv and stop")
    p.add_argument("--keep", action="store_true", help="keep mgail's run directories (printed)")
    p.add_argument("--_sb3-worker", dest="sb3_worker", choices=["1", "default"], help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.samples < 1 or args.rounds < 1:
        p.error("--samples and --rounds must be at least 1")
    return args


def main(argv):
    args = parse_args(argv)
    if args.sb3_worker:
        sb3_worker(args.sb3_worker, args.samples, args.seed)
        return
    took = ensure_venv()
    if args.setup_only:
        print(f"venv ready at {VENV}" + (f" (setup took {took:.0f} s)" if took else " (already up to date)"))
        return
    if not in_venv():
        py = str(venv_python())
        os.execv(py, [py, str(Path(__file__).resolve())] + argv)
    measure(args)


if __name__ == "__main__":
    main(sys.argv[1:])
