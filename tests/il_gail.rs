//! The GAIL family end to end on Pendulum-v1: λ = 0 reduces U-, V- and
//! M-GAIL to GAIL bit for bit, and imitation really happens.

mod common;

use mgail::il::run::RunFiles;
use mgail::il::{GailConfig, GailTrainer, Method, MethodConfig};
use mgail::rl::evaluate;

use common::gail_data as data;

fn config(method: Method, lambda: f64, iterations: u64) -> GailConfig {
    common::pendulum_gail(MethodConfig { lambda, ..MethodConfig::paper(method) }, iterations)
}

#[test]
fn lambda_zero_reduces_every_variant_to_gail_bit_for_bit() {
    let d = data();
    let run = |method: Method| -> String {
        let mut t = GailTrainer::new(config(method, 0.0, 4), &d.expert, std::slice::from_ref(&d.non_expert)).unwrap();
        let mut log = String::new();
        for _ in 0..4 {
            log.push_str(&format!("{:?}\n", t.iterate().unwrap()));
        }
        log.push_str(&format!("{:?}", t.evaluate().unwrap()));
        log
    };
    let gail = run(Method::Gail);
    for m in [Method::UGail, Method::VGail, Method::MGail] {
        assert_eq!(run(m), gail, "{m:?} with λ = 0 differs from GAIL");
    }
    // And λ > 0 does change M-GAIL.
    let mut t = GailTrainer::new(config(Method::MGail, 0.5, 4), &d.expert, std::slice::from_ref(&d.non_expert)).unwrap();
    let first = format!("{:?}", t.iterate().unwrap());
    assert_ne!(first, gail.lines().next().unwrap());
}

fn imitate(method: Method, lambda: f64, iterations: u64) -> (f64, Vec<f64>) {
    let d = data();
    let mut t = GailTrainer::new(config(method, lambda, iterations), &d.expert, std::slice::from_ref(&d.non_expert)).unwrap();
    let mut curve = Vec::new();
    for i in 0..iterations {
        t.iterate().unwrap();
        if (i + 1) % 10 == 0 {
            curve.push(t.evaluate().unwrap().mean());
        }
    }
    // The mean of the last three evaluations (iterations 130–150): one
    // evaluation of 20 episodes still swings with a single bad start.
    let tail = &curve[curve.len() - 3..];
    (tail.iter().sum::<f64>() / 3.0, curve)
}

#[test]
fn gail_and_m_gail_imitate_the_pendulum_expert() {
    let d = data();
    let gap = d.expert_return - d.random_return;
    eprintln!("expert {:.1}, random {:.1}", d.expert_return, d.random_return);
    for (method, lambda) in [(Method::Gail, 0.0), (Method::MGail, 0.5)] {
        let (final_return, curve) = imitate(method, lambda, 150);
        let closed = (final_return - d.random_return) / gap;
        eprintln!("{method:?}: {curve:.0?} → closes {:.0} % of the gap", closed * 100.0);
        assert!(closed >= 0.8, "{method:?} closed {:.0} % of the gap", closed * 100.0);
    }
}

#[test]
fn cli_train_writes_the_same_columns_for_every_method_and_summarize_reads_them() {
    let d = data();
    let dir = std::env::temp_dir().join(format!("mgail-train-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (e, n) = (dir.join("expert.npz"), dir.join("ne.npz"));
    mgail::data::npz::save(&d.expert, &e).unwrap();
    mgail::data::npz::save(&d.non_expert, &n).unwrap();
    let mut headers = Vec::new();
    let mut runs = Vec::new();
    for method in ["gail", "u-gail", "v-gail", "m-gail", "mm-gail"] {
        let out = dir.join(method);
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
            .args([
                "train",
                "--method",
                method,
                "--env",
                "Pendulum-v1",
                "--iterations",
                "3",
                "--samples-per-iteration",
                "200",
                "--eval-every",
                "1",
                "--expert",
            ])
            .arg(&e)
            .arg("--non-expert")
            .arg(&n)
            .arg("--out")
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success(), "{method}");
        let text = std::fs::read_to_string(out.join("progress.csv")).unwrap();
        assert_eq!(text.lines().count(), 5, "{method}: header, the evaluation before training, 3 rows");
        headers.push(text.lines().next().unwrap().to_owned());
        runs.push(out);
    }
    assert!(headers.windows(2).all(|w| w[0] == w[1]), "{headers:?}");
    assert!(headers[0].contains("p_ne1_N1") && headers[0].contains("disc_loss"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail")).arg("summarize").args(&runs).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("5 runs: total return") && text.contains("(SE"), "{text}");
    // Two runs against the other three: the comparison line carries the
    // three's means (as their own summary gives them) and the report's test
    // on the runs' totals and finals (each run's line of the first summary).
    let per_run = |text: &str, col: &str| -> Vec<f64> {
        text.lines()
            .filter(|l| l.contains(" iterations "))
            .map(|l| l.split_whitespace().skip_while(|w| *w != col).nth(1).unwrap().parse().unwrap())
            .collect()
    };
    let (totals, finals) = (per_run(&text, "total"), per_run(&text, "final"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
        .arg("summarize")
        .args(&runs[..2])
        .arg("--against")
        .args(&runs[2..])
        .output()
        .unwrap();
    let pair = String::from_utf8_lossy(&out.stdout).into_owned();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail")).arg("summarize").args(&runs[2..]).output().unwrap();
    let three = String::from_utf8_lossy(&out.stdout).into_owned();
    let (means, rule) = three.lines().last().unwrap().split_once("runs: ").unwrap().1.split_once(" (SE; ").unwrap();
    let means = means.replace(" (SE)", "");
    let p = |xs: &[f64]| format!("{:.3}", mgail::experiment::report::permutation_p(&xs[..2], &xs[2..], 11).unwrap());
    let expected =
        format!("against 3 runs: {means} ({}); p = {} (total), {} (final), ", rule.trim_end_matches(')'), p(&totals), p(&finals));
    assert!(pair.contains("2 runs: total return") && pair.contains(&expected), "{pair}\n{three}\n{expected}");
    // The runs' curves as a figure, a group per glob; a glob that matches
    // no run is an error naming it.
    let fig = dir.join("fig.svg");
    let glob = |label: &str, pattern: &str| format!("{label}={}", dir.join(pattern).display());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["plot", "--title", "five methods", "--out"])
        .arg(&fig)
        .args([glob("m or mm λ=0.5", "*m-gail"), glob("gail", "gail*")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    // A label may hold `=`.
    assert!(stdout.contains("m or mm λ=0.5: 2 runs") && stdout.contains("gail: 1 runs"), "{stdout}");
    let svg = std::fs::read_to_string(&fig).unwrap();
    assert!(svg.contains("five methods") && svg.contains("m or mm λ=0.5 (2)") && svg.contains("gail (1)"));
    assert!(dir.join("fig.png").exists());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["plot", "--out"])
        .arg(&fig)
        .arg(glob("none", "none*"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("none=") && err.contains("matches a run directory"), "{err}");
    // GAIL without non-expert data: every row has the header's columns.
    let lone = dir.join("gail-alone");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["train", "--method", "gail", "--env", "Pendulum-v1", "--iterations", "2", "--samples-per-iteration", "200", "--expert"])
        .arg(&e)
        .arg("--out")
        .arg(&lone)
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(lone.join("progress.csv")).unwrap();
    let widths: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
    assert!(widths.iter().all(|&w| w == widths[0]), "{widths:?}\n{text}");
    assert!(!text.lines().next().unwrap().contains("p_ne1_"), "no non-expert source, no columns for one");
    // A second run into the same directory is refused, not mixed in.
    let again = std::process::Command::new(env!("CARGO_BIN_EXE_mgail"))
        .args(["train", "--method", "gail", "--env", "Pendulum-v1", "--iterations", "1", "--expert"])
        .arg(&e)
        .arg("--out")
        .arg(&runs[0])
        .output()
        .unwrap();
    assert!(!again.status.success());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn interrupted_imitation_resumes_to_the_same_numbers() {
    let d = data();
    let dir = std::env::temp_dir().join(format!("mgail-gail-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (e, n) = (dir.join("expert.npz"), dir.join("ne.npz"));
    mgail::data::npz::save(&d.expert, &e).unwrap();
    mgail::data::npz::save(&d.non_expert, &n).unwrap();
    let mut c = config(Method::MGail, 0.5, 7);
    c.samples_per_iteration = 300;
    c.eval_every = 2;
    c.eval_episodes = 3;
    c.checkpoint_every = 3;
    let ne = vec![n.clone()];
    let straight = dir.join("straight");
    mgail::il::run::run(&c, &RunFiles::new(&e, &ne), &straight, &mut |_| {}).unwrap();
    let broken = dir.join("broken");
    // A run stopped after iteration 4 (evaluated and saved there, as the
    // straight run evaluates there too), then killed while writing row 5.
    mgail::il::run::run(&GailConfig { iterations: 4, ..c.clone() }, &RunFiles::new(&e, &ne), &broken, &mut |_| {}).unwrap();
    let mut f = std::fs::OpenOptions::new().append(true).open(broken.join("progress.csv")).unwrap();
    std::io::Write::write_all(&mut f, b"5,1500,0.5").unwrap();
    drop(f);
    let resumed = mgail::il::run::run(&c, &RunFiles::new(&e, &ne), &broken, &mut |_| {}).unwrap();
    let deterministic = |p: &std::path::Path| common::without_timings(&p.join("progress.csv"));
    assert_eq!(deterministic(&broken), deterministic(&straight));
    assert_eq!(resumed.curve.len(), 1 + 3 + 1, "evaluations at 0, 2, 4, 6, 7");
    // A state older than the log (saved at 3, rows up to 4 written): the
    // rows past the state are dropped and redone.
    let older = dir.join("older");
    mgail::il::run::run(&GailConfig { iterations: 3, ..c.clone() }, &RunFiles::new(&e, &ne), &older, &mut |_| {}).unwrap();
    let behind = dir.join("behind");
    mgail::il::run::run(&GailConfig { iterations: 4, ..c.clone() }, &RunFiles::new(&e, &ne), &behind, &mut |_| {}).unwrap();
    std::fs::copy(older.join("state.safetensors"), behind.join("state.safetensors")).unwrap();
    mgail::il::run::run(&c, &RunFiles::new(&e, &ne), &behind, &mut |_| {}).unwrap();
    assert_eq!(deterministic(&behind), deterministic(&straight));
    // Other data is refused.
    let err = mgail::il::run::run(&c, &RunFiles::new(&n, &ne), &broken, &mut |_| {}).unwrap_err().to_string();
    assert!(err.contains("other data"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// The held-out scores (#20) and the dedicated final evaluation only add
/// to a run's outputs: every other column of progress.csv keeps its
/// numbers; the scores appear at evaluations only; the final evaluation is
/// the last policy's on the final-evaluation stream.
#[test]
fn heldout_scores_and_final_evaluation_change_no_training_number() {
    use mgail::data::subsample::SubsampleConfig;
    let d = data();
    let dir = std::env::temp_dir().join(format!("mgail-gail-heldout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (trajectories, demos, n) = (dir.join("trajectories.npz"), dir.join("expert-N100.npz"), dir.join("ne.npz"));
    mgail::data::npz::save(&d.expert, &trajectories).unwrap();
    mgail::data::npz::save(&d.non_expert, &n).unwrap();
    // Two pieces of 50 from five trajectories: at least three held out.
    mgail::data::build::subsample_file(&d.expert, &trajectories, 100, &SubsampleConfig::default(), 3, &demos).unwrap();
    let ne = vec![n.clone()];
    let mut c = config(Method::MGail, 0.5, 6);
    c.samples_per_iteration = 300;
    c.eval_every = 2;
    c.eval_episodes = 3;
    let plain = dir.join("plain");
    let s_plain = mgail::il::run::run(&c, &RunFiles::new(&demos, &ne), &plain, &mut |_| {}).unwrap();
    let logged_config = GailConfig { log_heldout: true, final_eval_episodes: 4, ..c.clone() };
    let files = RunFiles { heldout_expert: Some(&trajectories), ..RunFiles::new(&demos, &ne) };
    let logged = dir.join("logged");
    let s_logged = mgail::il::run::run(&logged_config, &files, &logged, &mut |_| {}).unwrap();

    let table = |p: &std::path::Path| -> Vec<Vec<String>> {
        let t = std::fs::read_to_string(p.join("progress.csv")).unwrap();
        t.lines().map(|l| l.split(',').map(str::to_owned).collect()).collect()
    };
    let (a, b) = (table(&plain), table(&logged));
    let w = a[0].len();
    assert_eq!(&b[0][w - 2..w], ["heldout_acc", "heldout_logloss"]);
    assert_eq!(&b[0][w..], ["samples_per_sec", "wall_sec"], "timings stay last");
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra[..w - 2], rb[..w - 2], "the same numbers");
        assert_eq!(rb.len(), w + 2);
    }
    for row in &b[2..] {
        let it: u64 = row[0].parse().unwrap();
        let (acc, loss) = (&row[w - 2], &row[w - 1]);
        if it.is_multiple_of(2) {
            let (acc, loss): (f64, f64) = (acc.parse().unwrap(), loss.parse().unwrap());
            assert!((0.0..=1.0).contains(&acc) && loss.is_finite() && loss > 0.0, "iteration {it}: {acc} {loss}");
        } else {
            assert!(acc.is_empty() && loss.is_empty(), "iteration {it} is not evaluated");
        }
    }
    assert!(b[1][w - 2].is_empty(), "row 0 is before any agent batch");
    assert_eq!((s_plain.total_return, s_plain.final_return.clone()), (s_logged.total_return, s_logged.final_return.clone()));

    // The final evaluation, recomputed from the last checkpoint.
    let f = s_logged.final_evaluation.clone().expect("asked for");
    assert!(s_plain.final_evaluation.is_none());
    let last = mgail::rl::checkpoint::PolicyFile::load(&logged.join("checkpoints/policy-000006.safetensors")).unwrap();
    let seed = rand::Rng::next_u64(&mut mgail::rng::derive(c.seed, 9));
    let again = evaluate(&last.policy, "Pendulum-v1", 4, false, seed, 2).unwrap();
    assert_eq!((f.mean, f.episodes), (again.mean(), 4));
    assert!(f.se > 0.0);
    let periodic = evaluate(&last.policy, "Pendulum-v1", 3, false, rand::Rng::next_u64(&mut mgail::rng::derive(c.seed, 6)), 2).unwrap();
    assert_ne!(again.returns[..3], periodic.returns[..], "fresh reset draws, not the periodic evaluation's");
    let summary = std::fs::read_to_string(logged.join("summary.json")).unwrap();
    assert!(summary.contains("\"final_evaluation\""), "{summary}");
    assert!(!std::fs::read_to_string(plain.join("summary.json")).unwrap().contains("final_evaluation"));
    // A run at the defaults keeps its old identity: neither field in config.toml.
    let toml = std::fs::read_to_string(plain.join("config.toml")).unwrap();
    assert!(!toml.contains("log_heldout") && !toml.contains("final_eval_episodes"), "{toml}");

    // Logging held-out scores needs the trajectories D_E was cut from.
    let e = mgail::il::run::run(&logged_config, &RunFiles::new(&demos, &ne), &dir.join("x"), &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("--heldout-expert"), "{e}");
    let wrong = RunFiles { heldout_expert: Some(&n), ..RunFiles::new(&demos, &ne) };
    let e = mgail::il::run::run(&logged_config, &wrong, &dir.join("y"), &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("ne.npz") && e.contains("parent_sha256"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}
