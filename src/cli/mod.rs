//! Command-line interface: parses arguments into one [`Cli`] and dispatches.

mod bench;
mod data;
mod demo;
mod env;
mod imitate;
mod progress;
mod render;
mod results;
mod train;

use anyhow::Result;
use clap::{Parser, Subcommand};
use mgail::experiment::layout::GridDir;

/// The message of `err` and its causes, joined by `: ` as anyhow's `{:#}`
/// joins them, leaving out a cause whose text the message before already
/// holds: the library's errors write their source into their own message
/// (`{path}: {source}`, so that they read whole without anyhow), and the
/// chain would repeat it (an OS error printed twice).
pub fn error_message(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if text.is_empty() || out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// Imitation learning from a few expert and many non-expert demonstrations.
#[derive(Debug, Parser)]
#[command(name = "mgail", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Environments: list, replay actions, benchmark.
    #[command(subcommand)]
    Env(env::EnvCommand),
    /// Expert policies: train with TRPO.
    #[command(subcommand)]
    Expert(train::ExpertCommand),
    /// Policy checkpoints: evaluate, film.
    #[command(subcommand)]
    Policy(train::PolicyCommand),
    /// Tables (Markdown, LaTeX), intervals, tests against GAIL and figures
    /// for a grid, finished or not.
    Report {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Output folder.
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Imitation from D_E and the sets D_N: the GAIL family (GAIL, U-, V-,
    /// M-, MM-GAIL) or an offline baseline (BC, BC-all, DWBC, ISW-BC,
    /// DemoDICE: gradient steps on the datasets, no environment steps).
    Train(imitate::TrainArgs),
    /// Total and final return of imitation runs, with mean ± SE.
    Summarize(results::SummarizeArgs),
    /// Learning curves of groups of imitation runs (mean ± SE over each
    /// group's runs), as SVG and PNG.
    Plot(results::PlotArgs),
    /// Experiment grids: plan, run locally, status.
    #[command(subcommand)]
    Grid(GridCommand),
    /// Demonstration datasets: build, collect, subsample, inspect.
    #[command(subcommand)]
    Data(data::DataCommand),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Configuration files.
    #[command(subcommand)]
    Config(ConfigCommand),
    /// The end-to-end demo: expert, datasets, GAIL / U-GAIL / M-GAIL with
    /// two seeds, report with a figure (about five minutes on Hopper-v5).
    Demo(demo::DemoArgs),
}

#[derive(Debug, Subcommand)]
enum GridCommand {
    /// Expands a grid file into its cells (stable ids) and data builds;
    /// writes DIR/plan.json.
    Plan {
        /// Grid file (TOML); presets are in grids/.
        grid: std::path::PathBuf,
        /// Output folder.
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Builds the missing data, then runs the missing or unfinished cells
    /// of a planned grid, JOBS at a time, each resuming from its checkpoint.
    /// Within a task, cells run seed by seed.
    Run {
        /// Grid directory (with plan.json).
        dir: std::path::PathBuf,
        /// Cells run at once (default: the machine's cores; results do not
        /// depend on it).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only the cells whose id matches this glob (repeatable; any
        /// match selects), e.g. `'ant-v5_*_n100_*'` or `'*_s[0-2]_*'`.
        #[arg(long, value_name = "GLOB")]
        only: Vec<String>,
    },
    /// Copies the finished cells' results (what reports read, without
    /// checkpoints or datasets) into another folder, to commit or share.
    Export {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Destination folder.
        #[arg(long)]
        out: std::path::PathBuf,
        /// Keep every row of progress.csv (default: the evaluated rows and
        /// the last one).
        #[arg(long)]
        all_rows: bool,
        /// Copy each cell's last policy checkpoint too (and a
        /// checkpoints.csv naming it), for later evaluations.
        #[arg(long)]
        final_policies: bool,
    },
    /// Done / running / failed / pending cells, with an estimate of the time left.
    Status {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Parallel cells assumed by the estimate.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Writes Slurm job scripts: the data builds, and a job array of the
    /// cells not done yet (requeueable; a requeued cell resumes). Options
    /// not given here come from the grid file's `[slurm]` table.
    Slurm {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Partition (letters, digits and `_.,-`).
        #[arg(long)]
        partition: Option<String>,
        /// Account to charge (letters, digits and `_.,-`).
        #[arg(long)]
        account: Option<String>,
        /// Quality of service (letters, digits and `_.,-`).
        #[arg(long)]
        qos: Option<String>,
        /// Memory per node, an integer with an optional unit K, M, G or T
        /// (e.g. `4G`).
        #[arg(long)]
        mem: Option<String>,
        /// Time limit of each job, in one of sbatch's formats: minutes,
        /// minutes:seconds, hours:minutes:seconds, days-hours,
        /// days-hours:minutes, days-hours:minutes:seconds [default: the
        /// grid file's `[slurm] time`, else 24:00:00].
        #[arg(long)]
        time: Option<String>,
        /// CPUs per task, at least 1 (results do not depend on it)
        /// [default: the grid file's, else 2].
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// A further #SBATCH directive, one line starting with `--`, e.g.
        /// `--constraint=avx2` (repeatable; after the grid file's `[slurm]
        /// sbatch` lines).
        #[arg(long, value_name = "LINE", allow_hyphen_values = true)]
        sbatch_line: Vec<String>,
        /// A shell command run before mgail in every job, e.g. `module load
        /// gcc` (repeatable; written as given, one line each, after the
        /// grid file's `[slurm] setup` commands).
        #[arg(long, value_name = "CMD")]
        setup_command: Vec<String>,
        /// Most tasks per job array, at least 1 (the cluster's MaxArraySize
        /// − 1; Slurm's default allows 1000); more cells get several arrays
        /// [default: the grid file's, else 1000].
        #[arg(long)]
        max_array_size: Option<usize>,
        /// Only the cells whose id matches this glob (repeatable; any
        /// match selects), e.g. `'ant-v5_*_n100_*'` or `'*_s[0-2]_*'`.
        #[arg(long, value_name = "GLOB")]
        only: Vec<String>,
        /// Submit with sbatch, the cells depending on the data job.
        #[arg(long)]
        submit: bool,
    },
    /// Builds (or resumes) the data builds of a planned grid.
    Data {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Only the tasks of the cells whose id matches this glob (repeatable; any
        /// match selects), e.g. `'ant-v5_*_n100_*'` or `'*_s[0-2]_*'`.
        #[arg(long, value_name = "GLOB")]
        only: Vec<String>,
    },
    /// Runs one cell (what `grid run` starts for each cell).
    #[command(hide = true)]
    Cell {
        /// Grid directory.
        dir: std::path::PathBuf,
        /// Cell id.
        id: String,
    },
}

#[derive(Debug, Subcommand)]
enum ConfigCommand {
    /// Prints the reference of every config field (type, default, meaning)
    /// as Markdown: docs/config.md.
    Reference,
}

/// Parses the command line and runs the command. (One match arm per
/// command, each a call into the library: longer than 80 lines because the
/// dispatch table reads best whole.)
pub fn run() -> Result<()> {
    mgail::env::check_mujoco_version()?;
    let cli = Cli::parse();
    match cli.command {
        Command::Env(cmd) => env::run(cmd),
        Command::Expert(cmd) => train::expert(cmd),
        Command::Data(cmd) => data::run(cmd),
        Command::Grid(GridCommand::Plan { grid, out }) => grid_plan(&grid, &out),
        Command::Grid(GridCommand::Run { dir, jobs, only }) => grid_run(&dir, jobs, &only),
        Command::Grid(GridCommand::Status { dir, jobs }) => grid_status(&dir, jobs),
        Command::Grid(GridCommand::Export { dir, out, all_rows, final_policies }) => {
            let options = mgail::experiment::export::ExportOptions { all_rows, final_policy: final_policies };
            let e = mgail::experiment::export::export(&dir, &out, options)?;
            println!("{}: {} finished cells exported, {} not finished", out.display(), e.cells, e.missing);
            if e.without_policy > 0 {
                println!(
                    "{}: {} of them without a final policy (no checkpoints.csv in the cell: copied from an export?)",
                    out.display(),
                    e.without_policy
                );
            }
            Ok(())
        }
        Command::Grid(GridCommand::Cell { dir, id }) => match mgail::experiment::runner::run_cell(&dir, &id) {
            // Another runner's process has this cell: a distinct status, so
            // that the runner that started this one leaves the cell alone.
            Err(e) if e.is_locked() => {
                eprintln!("mgail: {e}");
                std::process::exit(mgail::experiment::runner::EXIT_CELL_HELD)
            }
            r => Ok(r?),
        },
        Command::Grid(GridCommand::Data { dir, only }) => Ok(mgail::experiment::runner::build_data(&dir, &only, &mut |_| {})?),
        Command::Grid(GridCommand::Slurm {
            dir,
            partition,
            account,
            qos,
            mem,
            time,
            cpus_per_task,
            max_array_size,
            only,
            sbatch_line,
            setup_command,
            submit,
        }) => {
            let options = mgail::experiment::slurm::SlurmOptions {
                partition,
                account,
                qos,
                mem,
                time,
                cpus_per_task,
                max_array_size,
                only,
                sbatch_lines: sbatch_line,
                setup_commands: setup_command,
            };
            let s = mgail::experiment::slurm::write_slurm(&dir, &std::env::current_exe()?, &options)?;
            if s.cells == 0 {
                println!("wrote {}; no cell left to run, nothing to submit", s.data.display());
                return Ok(());
            }
            println!("wrote {} and {} job array(s) of {} tasks in all", s.data.display(), s.arrays.len(), s.cells);
            if submit {
                let jobs = mgail::experiment::slurm::submit(&s)?;
                println!("submitted data job {}", jobs.data_job);
                for (array, job) in s.arrays.iter().zip(&jobs.array_jobs) {
                    println!("submitted {}: {job}", array.display());
                }
            }
            Ok(())
        }
        Command::Report { dir, out } => {
            let plan = mgail::experiment::runner::load_plan(&dir)?;
            let r = mgail::experiment::report::report(&dir, &plan, &out).map_err(anyhow::Error::msg)?;
            println!(
                "{} of {} cells reported ({} missing, {} damaged); {}",
                r.done,
                plan.cells.len(),
                r.missing.len(),
                r.damaged.len(),
                out.join("report.md").display()
            );
            for (id, why) in &r.damaged {
                eprintln!("mgail: damaged cell {id} left out: {why}");
            }
            Ok(())
        }
        Command::Train(args) => imitate::train(args),
        Command::Summarize(args) => results::summarize(args),
        Command::Plot(args) => results::plot(args),
        Command::Policy(cmd) => train::policy(cmd),
        Command::Bench(cmd) => bench::run(cmd),
        Command::Demo(args) => demo::run(args),
        Command::Config(ConfigCommand::Reference) => {
            print!("{}", mgail::reference::markdown());
            Ok(())
        }
    }
}

fn grid_plan(grid: &std::path::Path, out: &std::path::Path) -> Result<()> {
    let (g, plan) = mgail::experiment::grid::plan_file(grid, out)?;
    let path = GridDir::new(out).plan();
    let runs: u64 = plan.cells.len() as u64;
    // Agent samples of the online cells, gradient steps of the offline ones.
    // (In f64: a sum of budgets at their limits overflows u64.)
    let (mut samples, mut steps, mut offline) = (0.0, 0.0, 0usize);
    for c in &plan.cells {
        let budget = c.config.iterations() as f64 * c.config.x_per_iteration().0 as f64;
        if c.config.method().is_offline() {
            (steps, offline) = (steps + budget, offline + 1);
        } else {
            samples += budget;
        }
    }
    let offline =
        if offline > 0 { format!(" and {:.1}M gradient steps over the {offline} offline cells", steps / 1e6) } else { String::new() };
    println!(
        "{}: {runs} cells over {} environments, {:.1}M agent samples in all{offline}; plan in {}",
        g.name,
        plan.data.len(),
        samples / 1e6,
        path.display()
    );
    Ok(())
}

fn grid_run(dir: &std::path::Path, jobs: Option<usize>, only: &[String]) -> Result<()> {
    use mgail::experiment::runner::{CellStatus, RunnerEvent, Selection, cell_status, load_plan, run_grid};
    let plan = load_plan(dir)?;
    let selection = Selection::new(&plan, &GridDir::new(dir).plan(), only)?;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let exe = std::env::current_exe()?;
    let bar = progress::Bar::stages(20);
    let start = std::time::Instant::now();
    // The cells' bar is the whole run's (a task's last cells end while the
    // next task's run), so it counts every selected cell not done yet.
    // (less the cells of a task whose data build fails or is held).
    let mut left = plan.cells.iter().filter(|c| selection.contains(c) && cell_status(dir, &c.id) != CellStatus::Done).count() as u64;
    let mut ended = 0;
    let failed = run_grid(dir, jobs, &exe, &selection, &mut |e| {
        let cells_stage = |name: String, left: u64, ended: u64| {
            bar.stage(name, left);
            bar.set_position(ended);
        };
        match &e {
            RunnerEvent::Data(env) => bar.stage(format!("building data for {env}"), 0),
            RunnerEvent::Build(e) => bar.build_event(e),
            RunnerEvent::Cells { env, to_run, total } => {
                cells_stage(format!("{env}: {to_run} of its {total} cells queued, {jobs} at a time"), left, ended);
            }
            RunnerEvent::CellSkipped { .. } | RunnerEvent::CellDone { .. } => {
                ended += 1;
                bar.step();
            }
            RunnerEvent::DataFailed { env, waiting, .. } | RunnerEvent::DataHeld { env, waiting, .. } => {
                left = left.saturating_sub(*waiting as u64);
                cells_stage(format!("cells, {jobs} at a time ({env}'s wait)"), left, ended);
            }
            RunnerEvent::CellStarted { .. } => {}
        }
        if let Some(line) = e.notice(dir) {
            bar.say(line);
        }
    })?;
    bar.finish();
    let s = mgail::experiment::runner::status(dir, jobs)?;
    println!(
        "{} (whole grid): {} done, {} failed, {} pending ({:.0} s)",
        dir.display(),
        s.done,
        s.failed.len(),
        s.pending,
        start.elapsed().as_secs_f64()
    );
    if !failed.is_empty() {
        anyhow::bail!("{} cell(s) failed: {}", failed.len(), failed.join(", "));
    }
    Ok(())
}

fn grid_status(dir: &std::path::Path, jobs: usize) -> Result<()> {
    let s = mgail::experiment::runner::status(dir, jobs)?;
    let guess = if s.eta_guessed.is_empty() {
        String::new()
    } else {
        let parts: Vec<String> = s
            .eta_guessed
            .iter()
            .map(|g| match *g {
                "online" | "offline" => format!("the {g} cells"),
                m => mgail::il::AnyMethod::from_name(m).map_or_else(|| m.to_owned(), |a| a.label().to_owned()),
            })
            .collect();
        format!(" (a guess for {}: none of theirs has finished yet)", parts.join(", "))
    };
    let eta = s.eta_secs.map(|e| format!(", about {:.0} min left at {jobs} at a time{guess}", e / 60.0)).unwrap_or_default();
    println!("{} done, {} running, {} failed, {} pending{eta}", s.done, s.running, s.failed.len(), s.pending);
    for ((env, done, running, failed, pending), data) in s.per_env.iter().zip(&s.data) {
        println!("  {env}: {done} done, {running} running, {failed} failed, {pending} pending; {data}");
    }
    for id in &s.failed {
        println!("failed: {id} (log: {})", GridDir::new(dir).cell_log(id).display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::error_message;

    #[derive(Debug, thiserror::Error)]
    #[error("{path}: {source}")]
    struct Io {
        path: String,
        source: std::io::Error,
    }

    #[test]
    fn each_cause_is_printed_once() {
        let os = || std::io::Error::from_raw_os_error(2);
        let err = anyhow::Error::new(Io { path: "a.npz".into(), source: os() }).context("reading the expert data");
        let os_text = os().to_string();
        assert_eq!(error_message(&err), format!("reading the expert data: a.npz: {os_text}"));
        // A context that does not repeat its cause keeps it.
        let err = anyhow::Error::new(os()).context("a.npz");
        assert_eq!(error_message(&err), format!("a.npz: {os_text}"));
    }
}
