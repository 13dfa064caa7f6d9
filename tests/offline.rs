//! The offline baselines end to end through `mgail train --method`, on Pendulum
//! data made in the test (a TRPO expert, its demonstrations, non-expert
//! data from one of its early checkpoints): BC clones the expert, DWBC and
//! ISW-BC pick the expert rows out of an imperfect set, and an interrupted
//! run resumes to the numbers of an uninterrupted one.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use mgail::data::subsample::SubsampleConfig;
use mgail::rl::checkpoint::PolicyFile;
use mgail::rl::evaluate;

fn mgail() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mgail"))
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("mgail runs");
    assert!(out.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The Pendulum data of every test, made once per test binary.
struct Data {
    dir: PathBuf,
    /// 10 000 expert transitions (50 episodes).
    expert_10000: PathBuf,
    /// N = 100 expert transitions, two sub-trajectories of 50 steps.
    expert_100: PathBuf,
    /// N = 100 expert transitions drawn one by one (sub-trajectories of
    /// length 1): a random sample of the expert's transitions.
    expert_100_random: PathBuf,
    /// 5000 further expert transitions (other episodes).
    more_expert: PathBuf,
    /// 10 000 transitions of an early checkpoint of the expert's run.
    non_expert: PathBuf,
}

const EXPERT: &str = r#"
samples_per_iteration = 2000
eval_every = 0
checkpoint_every = 5
[gae]
gamma = 0.95
lambda = 0.95
[value]
epochs = 10
[value.adam]
lr = 1e-3
"#;

fn data() -> &'static Data {
    static DATA: OnceLock<Data> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("mgail-offline-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("expert.toml"), EXPERT).unwrap();
        let e = dir.join("expert");
        run(mgail()
            .args(["expert", "train", "--env", "Pendulum-v1", "--iterations", "40", "--config"])
            .arg(dir.join("expert.toml"))
            .arg("--out")
            .arg(&e));
        let ckpt = |it: u32| e.join(format!("checkpoints/policy-{it:06}.safetensors"));
        let d = Data {
            expert_10000: dir.join("expert-10000.npz"),
            expert_100: dir.join("expert-100.npz"),
            expert_100_random: dir.join("expert-100-random.npz"),
            more_expert: dir.join("more-expert.npz"),
            non_expert: dir.join("non-expert.npz"),
            dir,
        };
        let collect = |it: u32, n: &str, seed: &str, out: &Path| {
            run(mgail()
                .args(["data", "collect", "--checkpoint"])
                .arg(ckpt(it))
                .args(["--transitions", n, "--seed", seed, "--out"])
                .arg(out));
        };
        collect(40, "10000", "0", &d.expert_10000);
        collect(40, "5000", "2", &d.more_expert);
        collect(10, "10000", "3", &d.non_expert);
        run(mgail().args(["data", "subsample", "--input"]).arg(&d.expert_10000).args(["--n", "100", "--out"]).arg(&d.expert_100));
        let source = mgail::data::npz::load(&d.expert_10000).unwrap();
        let one_by_one = SubsampleConfig { subtrajectory_length: 1, ..SubsampleConfig::default() };
        mgail::data::build::subsample_file(&source, &d.expert_10000, 100, &one_by_one, 0, &d.expert_100_random).unwrap();
        d
    })
}

fn offline(method: &str, expert: &Path, non_experts: &[&Path], out: &Path, extra: &[&str]) -> String {
    let mut cmd = mgail();
    cmd.args(["train", "--method", method, "--env", "Pendulum-v1", "--expert"]).arg(expert);
    for n in non_experts {
        cmd.arg("--non-expert").arg(n);
    }
    run(cmd.args(extra).arg("--out").arg(out))
}

/// The episode returns of a run's last policy on `episodes` episodes of
/// the final evaluation's seeds (the same for every method of a seed).
fn final_returns(dir: &Path, episodes: usize) -> Vec<f64> {
    let index = std::fs::read_to_string(dir.join("checkpoints.csv")).unwrap();
    let last = index.lines().last().unwrap().split(',').nth(1).unwrap().to_owned();
    let policy = PolicyFile::load(&dir.join(last)).unwrap().policy;
    evaluate::evaluate(&policy, "Pendulum-v1", episodes, false, 12345, 2).unwrap().returns
}

#[test]
fn bc_clones_the_pendulum_expert_from_10000_transitions() {
    let d = data();
    let out = d.dir.join("bc");
    let text = offline("bc", &d.expert_10000, &[], &out, &["--iterations", "4", "--steps-per-iteration", "500", "--eval-every", "2"]);
    assert!(text.contains("final return"), "{text}");
    let returns = final_returns(&out, 20);
    let mean = returns.iter().sum::<f64>() / 20.0;
    assert!(mean >= -400.0, "BC on 10 000 expert transitions: {mean}");
    // It learned: the policy before training (row 0) is far below.
    let progress = std::fs::read_to_string(out.join("progress.csv")).unwrap();
    let row0: f64 = progress.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    assert!(row0 < -700.0, "{row0}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["final_return"]["value"].as_f64().unwrap() >= -400.0, "{summary}");
}

/// The papers' setting: the supplementary set holds expert transitions
/// among worse ones (here 5000 expert transitions and 10 000 of the
/// expert's tenth iteration, at about −1050), beside N = 100 expert
/// demonstrations. BC-all clones the mixture; a weighting method must
/// end no lower than BC-all. Tolerance: twice the standard error of the
/// paired difference of the last policies' returns on the same 30
/// evaluation episodes (the spread of Pendulum's random starts), a
/// one-sided test at about 2 %. D_E is the random sample of 100 expert
/// transitions (see the DWBC test). Returns (method's mean, BC-all's mean,
/// tolerance).
fn against_bc_all(method: &str) -> (f64, f64, f64) {
    let d = data();
    let steps = ["--iterations", "6", "--steps-per-iteration", "500", "--eval-every", "3"];
    let sets = [d.more_expert.as_path(), d.non_expert.as_path()];
    let mut returns = Vec::new();
    for m in ["bc-all", method] {
        let out = d.dir.join(format!("imperfect-{method}-{m}"));
        offline(m, &d.expert_100_random, &sets, &out, &steps);
        returns.push(final_returns(&out, 30));
    }
    let diff: Vec<f64> = returns[1].iter().zip(&returns[0]).map(|(a, b)| a - b).collect();
    let n = diff.len() as f64;
    let mean = diff.iter().sum::<f64>() / n;
    let sd = (diff.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0)).sqrt();
    let (m, b) = (returns[1].iter().sum::<f64>() / n, returns[0].iter().sum::<f64>() / n);
    eprintln!("{method}: {m:.1}, bc-all {b:.1}, difference {mean:.1} ± {:.1}", sd / n.sqrt());
    (m, b, 2.0 * sd / n.sqrt())
}

#[test]
fn isw_bc_ends_no_lower_than_bc_all_on_an_imperfect_set() {
    let (m, b, tolerance) = against_bc_all("isw-bc");
    assert!(m >= b - tolerance, "ISW-BC ends at {m:.1}, below BC-all's {b:.1} by more than {tolerance:.1}");
}

/// The issue's expectation for DWBC. D_E here is N = 100 transitions drawn
/// one by one from the expert's (`expert_100_random`), as the weighting
/// methods assume: PU learning, DWBC's and ISW-BC's, takes the labelled
/// positives for a random sample of the positive class. The paper's two
/// 50-step pieces (`expert_100`) are not one on Pendulum: both hold only
/// the balancing phase (cos θ > 0.99 in every row) while 19 % of the
/// expert's rows are swing-up, so the PU discriminator's optimum
/// d* = η·ρ_E/ρ_O gives the swing-up rows weight 0 and DWBC is BC on the
/// balancing phase; on those pieces it ended at −1357 against BC-all's
/// −990 (each loss, weight and gradient matching the authors' code and
/// tested against hand values and finite differences). On the random
/// sample, measured on this machine: DWBC −510 against BC-all's −987,
/// ISW-BC −1050 (within the tolerance below). See docs/baselines.md.
#[test]
fn dwbc_ends_no_lower_than_bc_all_on_an_imperfect_set() {
    let (m, b, tolerance) = against_bc_all("dwbc");
    assert!(m >= b - tolerance, "DWBC ends at {m:.1}, below BC-all's {b:.1} by more than {tolerance:.1}");
}

/// progress.csv without the timing columns.
fn without_timings(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("progress.csv")).unwrap();
    text.lines().map(|l| l.split(',').take(10).collect::<Vec<_>>().join(",")).collect()
}

#[test]
fn an_interrupted_or_extended_run_resumes_to_the_numbers_of_an_uninterrupted_one() {
    let d = data();
    let sets = [d.non_expert.as_path()];
    let args = |n: &'static str| vec!["--iterations", n, "--steps-per-iteration", "100", "--eval-every", "2", "--seed", "3"];
    let config = d.dir.join("resume.toml");
    std::fs::write(&config, "checkpoint_every = 2\neval_episodes = 2\n").unwrap();
    let with_config = |mut a: Vec<&'static str>| {
        a.extend(["--config", config.to_str().unwrap()].map(|s| Box::leak(s.to_owned().into_boxed_str()) as &str));
        a
    };
    let straight = d.dir.join("resume-straight");
    offline("dwbc", &d.expert_100, &sets, &straight, &with_config(args("12")));
    let rows = without_timings(&straight);
    assert_eq!(rows.len(), 14, "the header, row 0 and 12 iterations");

    // Stopped at 6, extended to 12.
    let extended = d.dir.join("resume-extended");
    offline("dwbc", &d.expert_100, &sets, &extended, &with_config(args("6")));
    offline("dwbc", &d.expert_100, &sets, &extended, &with_config(args("12")));
    assert_eq!(without_timings(&extended), rows);

    // Killed mid-run, then the same command again.
    let killed = d.dir.join("resume-killed");
    let mut cmd = mgail();
    cmd.args(["train", "--method", "dwbc", "--env", "Pendulum-v1", "--expert"]).arg(&d.expert_100).arg("--non-expert").arg(&d.non_expert);
    cmd.args(with_config(args("12"))).arg("--out").arg(&killed);
    let mut child = cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while std::fs::read_to_string(killed.join("progress.csv")).map_or(0, |t| t.lines().count()) < 6 {
        assert!(std::time::Instant::now() < deadline, "the run made no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = without_timings(&killed).len();
    offline("dwbc", &d.expert_100, &sets, &killed, &with_config(args("12")));
    assert_eq!(without_timings(&killed), rows, "killed after {before} rows");

    // Another config in the same directory is refused, naming run.json.
    let mut cmd = mgail();
    cmd.args(["train", "--method", "dwbc", "--env", "Pendulum-v1", "--expert"]).arg(&d.expert_100).arg("--non-expert").arg(&d.non_expert);
    let out = cmd.args(["--iterations", "12", "--seed", "4"]).arg("--out").arg(&killed).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("run.json") && err.contains("another config"), "{err}");

    // The log of another version (here: without the `nonexpert_weight`
    // column, as before it) is not continued, and nothing is written.
    let old = d.dir.join("resume-old-version");
    offline("dwbc", &d.expert_100, &sets, &old, &with_config(args("6")));
    let log = old.join("progress.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    let cut: String = text
        .lines()
        .map(|l| format!("{}\n", l.split(',').enumerate().filter(|&(i, _)| i != 9).map(|(_, f)| f).collect::<Vec<_>>().join(",")))
        .collect();
    assert!(text.lines().next().unwrap().split(',').nth(9) == Some("nonexpert_weight"), "{text}");
    std::fs::write(&log, &cut).unwrap();
    // As that version's run.json says (a rewrite would name this one).
    let run_json = std::fs::read_to_string(old.join("run.json")).unwrap();
    let version = format!("\"mgail_version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(run_json.contains(&version), "{run_json}");
    let run_json = run_json.replace(&version, "\"mgail_version\": \"0.0.1-old\"");
    std::fs::write(old.join("run.json"), &run_json).unwrap();
    let mut cmd = mgail();
    cmd.args(["train", "--method", "dwbc", "--env", "Pendulum-v1", "--expert"]).arg(&d.expert_100).arg("--non-expert").arg(&d.non_expert);
    let out = cmd.args(with_config(args("12"))).arg("--out").arg(&old).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("progress.csv") && err.contains("another version") && err.contains("nonexpert_weight"), "{err}");
    assert_eq!(std::fs::read_to_string(&log).unwrap(), cut);
    assert_eq!(std::fs::read_to_string(old.join("run.json")).unwrap(), run_json);
}

/// `mgail train` takes either kind of method; a flag of the other kind is
/// an error that names it, before any data is read.
#[test]
fn a_flag_of_the_other_kind_is_an_error() {
    for (method, flag, value) in
        [("bc", "--lambda", "0.1"), ("dwbc", "--samples-per-iteration", "100"), ("gail", "--steps-per-iteration", "10")]
    {
        let out = mgail()
            .args(["train", "--method", method, "--env", "Pendulum-v1", "--expert", "absent.npz", "--out", "absent-run", flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(&format!("{flag} does not apply")), "{method} {flag}: {err}");
    }
    // A setting the method does not read (it would be recorded in the
    // config and change no number).
    for (method, flag, why) in [
        ("gail", "--lambda", "GAIL has no λ"),
        ("m-gail", "--omega", "ω is MM-GAIL's"),
        ("pu-gail", "--omega", "ω is MM-GAIL's"),
        ("v-gail", "--eta", "η is PU-GAIL's"),
    ] {
        let out = mgail()
            .args(["train", "--method", method, "--env", "Pendulum-v1", "--expert", "absent.npz", "--out", "absent-run", flag, "0.1"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(&format!("{flag} does not apply to")) && err.contains(why), "{method} {flag}: {err}");
    }
    let out = mgail().args(["train", "--method", "bc-al", "--env", "Pendulum-v1", "--expert", "a.npz", "--out", "b"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("bc-all") && err.contains("m-gail"), "{err}");
}
