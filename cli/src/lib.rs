//! The `parallel-npd` command-line tool over the `parallel_npd` library: argument parsing,
//! progress bars, signals and exit codes. With no arguments it runs the paper's scene and writes
//! `out/paper.rrd` and the figures under `out/`.
//!
//! [`main`] is the whole tool; the binary is one call to it.
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

/// `println!` that hands a failed write (a closed pipe) back with `?` instead of panicking:
/// `main` ends quietly on a broken pipe, as ripgrep does.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?
    }};
}

mod calibrate;
mod dynamics;
mod excite;
mod exit;
mod inspect;
mod progress;
mod run;
mod signals;
mod suite;
mod sweep;

use clap::{Parser, Subcommand};
use parallel_npd::runner::{Accuracy, ModelKind, Stop};
use parallel_npd::scene::{self, AnyScene, Kind, ModelChoice, Source};
use std::path::PathBuf;

/// What `parallel-npd` with no arguments runs: the paper's scene (a file of that name in the
/// working directory, else the shipped one).
const DEFAULT_SCENE: &str = "paper";

#[derive(Parser)]
#[command(
    name = "parallel-npd",
    version,
    about = "Neural PD control of redundantly actuated parallel robots on rapier, checked by an analytic model",
    after_help = exit::TABLE
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(clap::Args, Default)]
pub(crate) struct Outputs {
    /// Save a rerun recording to this file.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Start the rerun viewer (must be installed; see the README).
    #[arg(long)]
    spawn: bool,
    /// Stream to a running viewer at this gRPC address.
    #[arg(long)]
    connect: Option<String>,
    /// Serve the run to rerun's web viewer (open the printed address in a browser); the
    /// process keeps serving after the run until Ctrl-C. Needs the `web_viewer` feature.
    #[cfg(feature = "web_viewer")]
    #[arg(long)]
    serve_web: bool,
    /// Write the trace as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the figures (Figs. 3 and 4) into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Format of the figures: png, or svg for papers.
    #[arg(long, value_parser = ["png", "svg"])]
    plots_format: Option<String>,
    /// Print a machine-readable summary instead of the table.
    #[arg(long)]
    json: bool,
    /// Skip the outputs the scene's `[outputs]` names (the ones given here are still written).
    #[arg(long)]
    no_outputs: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene.
    #[command(
        after_help = "Examples:\n  parallel-npd run paper                      # the shipped scene, its [outputs] under out/\n  parallel-npd run my.toml --model analytic --duration 2 --csv run.csv --no-outputs\n  parallel-npd run tuned --rrd tuned.rrd --json"
    )]
    Run {
        /// Scene file, or the name of a shipped scene (`parallel-npd list`).
        scene: String,
        /// Override the scene's model: engine, analytic or both.
        #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<ModelChoice>))]
        model: Option<ModelChoice>,
        /// Override the scene's duration, s.
        #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
        duration: Option<f64>,
        /// Record every N steps (default: the scene's, or every 10 ms).
        #[arg(long, allow_negative_numbers = true)]
        record_every: Option<usize>,
        /// The engine's accuracy preset instead of the scene's iterations and joints: fast,
        /// balanced or precise (docs/performance.md).
        #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<Accuracy>))]
        accuracy: Option<Accuracy>,
        /// Largest estimated size of all outputs together, bytes; a run past it does not start.
        #[arg(long, default_value_t = 2e9, allow_negative_numbers = true, value_parser = crate::finite)]
        max_output: f64,
        /// Replace the scene's `[estimate]` with the one in this file (a file of only an
        /// `[estimate]` table, as `identify kinematics --write` makes).
        #[arg(long, value_name = "FILE")]
        estimate: Option<PathBuf>,
        #[command(flatten)]
        out: Outputs,
    },
    /// Run engine and analytic model and report their agreement, with a verdict.
    #[command(
        after_help = "Examples:\n  parallel-npd compare swing --duration 2\n  parallel-npd compare tuned --max-dx 1e-4 --json --rrd both.rrd"
    )]
    Compare {
        /// Scene file, or the name of a shipped scene.
        scene: String,
        /// Override the duration, s.
        #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
        duration: Option<f64>,
        /// The engine's accuracy preset instead of the scene's iterations and joints: fast,
        /// balanced or precise.
        #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<Accuracy>))]
        accuracy: Option<Accuracy>,
        /// JSON output.
        #[arg(long)]
        json: bool,
        /// Save both runs and their difference as a rerun recording.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// The largest engine-minus-analytic distance of the end effector that still agrees, m
        /// (the published bands are 4 um to 0.4 mm; default 1 mm).
        #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true, value_parser = crate::finite)]
        max_dx: f64,
    },
    /// Validate a scene and print the Theorem 4 report, at X_d and worst along a run of the
    /// analytic model (the run's fault, if any, is the exit code).
    #[command(after_help = "Example:\n  parallel-npd check scenes/tuned.toml --duration 2")]
    Check {
        /// Scene file, or the name of a shipped scene.
        scene: String,
        /// Length of the analytic run for the worst case, s (default: the scene's; 0 skips it).
        #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
        duration: Option<f64>,
    },
    /// Print what a scene resolves to, as JSON: the true and estimated robots, X(t0), the
    /// joint angles there, the time step (for external tools such as `peers/mujoco`).
    #[command(after_help = "Example:\n  parallel-npd describe paper > paper.json")]
    Describe {
        /// Scene file, or the name of a shipped scene.
        scene: String,
    },
    /// List the shipped scenes, sweeps and the task suite, with their descriptions.
    #[command(after_help = "Example:\n  parallel-npd list")]
    List,
    /// Print a shipped scene, sweep or suite, to start your own from
    /// (`parallel-npd show paper > my.toml`).
    #[command(
        after_help = "Examples:\n  parallel-npd show paper > my.toml\n  parallel-npd show sweeps/camera"
    )]
    Show {
        /// Its name (`paper`, `sweeps/gains`, `suite`) or its path (`scenes/paper.toml`).
        name: String,
    },
    /// Run a robustness sweep (Monte-Carlo draws and grids over a scene, several laws on
    /// identical draws): samples.csv, summary.json and figures in --out.
    #[command(
        after_help = "Examples:\n  parallel-npd sweep kinematic_uncertainty --samples 100\n  parallel-npd sweep payload --shard 1/4 --out shards/s1   # then: parallel-npd merge ...\n  parallel-npd sweep my_sweep.toml --resume --out out/sweeps/my_sweep"
    )]
    Sweep {
        /// Sweep file, or the name of a shipped sweep (`parallel-npd list`).
        sweep: String,
        #[command(flatten)]
        request: sweep::Request,
    },
    /// Run the task suite (every robot x task x law, in parallel) and print one table.
    #[command(
        after_help = "Examples:\n  parallel-npd suite\n  parallel-npd suite --model engine --json > rows.json\n  parallel-npd suite --model engine --markdown   # the README's tables"
    )]
    Suite {
        /// Suite file, or the name of a shipped suite.
        #[arg(default_value = "suite")]
        suite: String,
        /// Which model(s): engine, analytic or both.
        #[arg(long, default_value = "both", value_parser = clap::builder::ValueParser::new(str::parse::<ModelChoice>))]
        model: ModelChoice,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        threads: usize,
        /// Print the rows as JSON.
        #[arg(long, conflicts_with = "markdown")]
        json: bool,
        /// Print Markdown tables: one row per robot and task, one column per law (the first
        /// model's runs), then each law's torque and internal force.
        #[arg(long)]
        markdown: bool,
        /// Another directory the suite's scenes may come from (they must otherwise lie under
        /// the suite file's own directory, links followed); may be given more than once.
        #[arg(long, value_name = "DIR")]
        allow_root: Vec<std::path::PathBuf>,
    },
    /// Measure a simulated rig: the scene's true robot at seeded poses around X(t0), read by
    /// encoders and a camera with the scene's noise (or the flags'); a measurement set as CSV.
    #[command(
        after_help = "Examples:\n  parallel-npd collect tuned --poses 40 --out poses.csv\n  parallel-npd collect four_rrr --poses 30 --select o4 --encoder-offsets 0.01,-0.02,0.005,0 --out rig.csv"
    )]
    Collect {
        /// Scene file, or the name of a shipped scene.
        scene: String,
        #[command(flatten)]
        request: calibrate::CollectRequest,
    },
    /// Design an excitation trajectory for dynamic identification: a finite Fourier series
    /// about X(t0), its coefficients chosen for the base regressor's condition number (or
    /// D-optimality) on the scene's estimate, within a region, a distance from singularities
    /// and a torque limit; written as a scene that follows it and logs every step.
    #[command(
        after_help = "Example:\n  parallel-npd excite tuned --period 2 --torque-limit 1 --out excite.toml\n  parallel-npd run excite.toml --model engine --csv log.csv --no-outputs\n  parallel-npd identify dynamics log.csv --scene excite.toml"
    )]
    Excite {
        /// Scene file, or the name of a shipped scene.
        scene: String,
        #[command(flatten)]
        request: excite::ExciteRequest,
    },
    /// Identify a model from measurements: `identify kinematics DATA.csv --scene SCENE`.
    Identify {
        #[command(subcommand)]
        what: Identify,
    },
    /// Join finished shards of one sweep into one directory (the same outputs as one run).
    #[command(
        after_help = "Example:\n  parallel-npd merge --out out/sweeps/payload shards/s1 shards/s2"
    )]
    Merge {
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// The shard directories.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Format of the figures.
        #[arg(long, value_parser = ["png", "svg"], default_value = "png")]
        plots_format: String,
        /// Print summary.json instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// What `identify` identifies.
#[derive(Debug, Subcommand)]
enum Identify {
    /// Kinematic calibration: base points, link lengths, encoder zero offsets (and a
    /// platform's attachment points) by Levenberg-Marquardt on every branch's loop residual;
    /// prints the estimate with standard errors, what the poses cannot determine, the error
    /// on held-out poses and the observability indices; `--write` saves the `[estimate]`.
    #[command(
        after_help = "Example:\n  parallel-npd collect tuned --poses 40 --out poses.csv\n  parallel-npd identify kinematics poses.csv --scene tuned --write calibrated.toml\n  parallel-npd run tuned --estimate calibrated.toml"
    )]
    Kinematics(calibrate::IdentifyRequest),
    /// Dynamic identification: the base parameters of eq. (8) (each branch's five, the
    /// payload's or platform's, the joints' damping) by least squares from a run's log, its
    /// velocities and accelerations by a zero-phase local fit; which parameters enter only
    /// through others, standard errors, the error on the held-out end of the log, and physical
    /// consistency.
    #[command(
        after_help = "Example:\n  parallel-npd run circle --model engine --record-every 1 --csv log.csv --no-outputs\n  parallel-npd identify dynamics log.csv --scene circle"
    )]
    Dynamics(dynamics::DynamicsRequest),
}

/// A number argument: finite (a NaN or an infinity is refused, not carried into a run).
pub(crate) fn finite(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("`{v}` is not a finite number")),
        Err(e) => Err(format!("`{s}`: {e}")),
    }
}

pub(crate) fn parse_model_kind(s: &str) -> Result<ModelKind, String> {
    match s {
        "analytic" => Ok(ModelKind::Analytic),
        "engine" => Ok(ModelKind::Engine),
        _ => Err(format!(
            "`{s}` is not a model: expected `analytic` or `engine`"
        )),
    }
}

/// The tool: parses the process's arguments, runs the command and exits with its code (0 on
/// success, 2 for bad input; see the README for the others).
pub fn main() -> ! {
    main_with(parallel_npd::scene::Registry::new())
}

/// The tool with the laws of `laws` added to the built-in ones: a user's own `main` gets every
/// subcommand (`run`, `compare`, `check`, `sweep`, `suite`, ...) with `law = "their_name"` in
/// scenes, sweeps and suites.
///
/// ```no_run
/// use parallel_npd::control::{Controller, ZeroTorque};
/// use parallel_npd::scene::Registry;
///
/// #[derive(serde::Deserialize)]
/// #[serde(deny_unknown_fields)]
/// struct Idle {}
///
/// fn main() {
///     let laws = Registry::new().with_law("idle", |_: &Idle, at: &parallel_npd::scene::LawContext| {
///         Ok(Controller::fixed(ZeroTorque::new(at.actuators())))
///     });
///     match laws {
///         Ok(laws) => parallel_npd_cli::main_with(laws),
///         Err(e) => eprintln!("error: {e}"),
///     }
/// }
/// ```
pub fn main_with(laws: parallel_npd::scene::Registry) -> ! {
    if let Err(e) = laws.install() {
        eprintln!("error: {e}");
        std::process::exit(exit::INPUT);
    }
    let cli = parse_arguments();
    let stop = match signals::Interrupts::install() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot install the signal handlers: {e}");
            std::process::exit(2);
        }
    };
    let result = dispatch(cli.command, &stop);
    match result {
        Ok(code) => std::process::exit(code),
        // Whoever read our output has gone (`... | head`): nothing more to say.
        Err(e) if is_broken_pipe(&e) => std::process::exit(0),
        Err(e) => {
            eprintln!(
                "error: {}",
                parallel_npd::scene::printable(&format!("{e:#}"))
            );
            std::process::exit(exit::of_error(&e));
        }
    }
}

/// The arguments, `sweep --help` listing every parameter a sweep may vary with its unit.
fn parse_arguments() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let command = Cli::command().mut_subcommand("sweep", |c| c.after_long_help(vary_help()));
    let matches = command.get_matches();
    Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}

/// The parameters of `[[vary]]`, as `sweep --help` lists them.
fn vary_help() -> String {
    let mut text =
        String::from("Parameters a sweep may vary (`[[vary]] param`), with their units:\n");
    for p in &parallel_npd::sweep::PARAMS {
        let only = if p.platform_only {
            "  (platform robots)"
        } else {
            ""
        };
        text += &format!(
            "  {:<28} {:<14} {}{only}\n",
            p.name,
            p.unit,
            p.param.meaning()
        );
    }
    text + "\nExamples:\n  parallel-npd sweep kinematic_uncertainty --samples 100\n  \
        parallel-npd sweep payload --shard 1/4 --out shards/s1   # then: parallel-npd merge ...\n  \
        parallel-npd sweep my_sweep.toml --resume --out out/sweeps/my_sweep"
}

/// Runs one command; the exit code, or an error for exit code 2.
fn dispatch(command: Option<Command>, stop: &signals::Interrupts) -> anyhow::Result<i32> {
    match command {
        // The paper's scene with the outputs its own `[outputs]` section names.
        None => {
            let req = run::Request {
                model: None,
                duration: None,
                record_every: None,
                accuracy: None,
                max_output: 2e9,
                estimate: None,
            };
            run::run(DEFAULT_SCENE, req, Outputs::default(), stop)
        }
        Some(Command::Run {
            scene,
            model,
            duration,
            record_every,
            accuracy,
            max_output,
            estimate,
            out,
        }) => {
            let req = run::Request {
                model,
                duration,
                record_every,
                accuracy,
                max_output,
                estimate,
            };
            run::run(&scene, req, out, stop)
        }
        Some(Command::Compare {
            scene,
            duration,
            accuracy,
            json,
            rrd,
            max_dx,
        }) => inspect::compare(
            (&scene, accuracy),
            duration,
            (json, max_dx),
            rrd.as_deref(),
            stop,
        ),
        Some(Command::Check { scene, duration }) => inspect::check(&scene, duration, stop),
        Some(Command::Describe { scene }) => inspect::describe(&scene),
        Some(Command::List) => inspect::list(),
        Some(Command::Show { name }) => inspect::show(&name),
        Some(Command::Sweep {
            sweep: file,
            request,
        }) => sweep::sweep(&file, request, stop),
        Some(Command::Suite {
            suite: file,
            model,
            threads,
            json,
            markdown,
            allow_root,
        }) => {
            let format = match (json, markdown) {
                (true, _) => suite::Format::Json,
                (_, true) => suite::Format::Markdown,
                _ => suite::Format::Table,
            };
            suite::suite(&file, model, threads, format, &allow_root, stop)
        }
        Some(Command::Collect { scene, request }) => calibrate::collect_command(&scene, request),
        Some(Command::Excite { scene, request }) => excite::excite(&scene, request, stop),
        Some(Command::Identify {
            what: Identify::Kinematics(req),
        }) => calibrate::identify_kinematics(req),
        Some(Command::Identify {
            what: Identify::Dynamics(req),
        }) => dynamics::identify_dynamics(req),
        Some(Command::Merge {
            out,
            shards,
            plots_format,
            json,
        }) => sweep::merge(&out, &shards, &plots_format, json, stop),
    }
}

/// Whether `e` is a write to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The exit code of a run that ended with `stop`: 0, the signal's, or the fault's.
pub(crate) fn stop_code(stop: &Stop, signals: &signals::Interrupts) -> i32 {
    exit::of_stop(stop, signals.exit_code())
}

/// The scene `arg` names (a file, or a shipped scene of any kind), its warnings printed.
pub(crate) fn load(arg: &str) -> anyhow::Result<AnyScene> {
    let p = scene::open(&Source::resolve(arg, Kind::Scene)?)?;
    for w in p.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(p)
}
