//! `rrs3`: the command-line front end. It parses arguments, calls the library and formats
//! the results; no mechanics lives here. Angles on the terminal are in degrees; files and
//! `--json` output are SI (m, rad, N, N·m).

mod cmd_bench;
mod cmd_design;
mod cmd_dynamics;
mod cmd_excite;
mod cmd_export_mjcf;
mod cmd_fk;
mod cmd_identify;
mod cmd_ik;
mod cmd_model;
mod cmd_paper;
mod cmd_simulate;
mod cmd_trajectory;
mod cmd_velocity;
mod cmd_view;
mod cmd_workspace;
mod common;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Kinematic and dynamic analysis of 3-RRS spatial parallel manipulators.
///
/// Every command works on the embedded default model (the IZTECH manipulator with the
/// paper's load case) unless --model FILE names a TOML model file; `rrs3 model` prints the
/// default as a template. Angles typed on the command line and printed in tables are in
/// degrees; --json output and every file are in SI units (m, rad, N, N·m).
#[derive(Parser)]
#[command(name = "rrs3", version, propagate_version = true)]
struct Cli {
    /// TOML model file (default: the embedded IZTECH model; see `rrs3 model`).
    #[arg(long, global = true, value_name = "FILE")]
    model: Option<std::path::PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: the whole analysis of the model as an HTML report with CSV and figures.
    Paper(cmd_paper::Args),
    /// Print the model in use as TOML (a template for --model files).
    Model(cmd_model::Args),
    /// Inverse kinematics: the joint angles of every working mode for a platform pose.
    Ik(cmd_ik::Args),
    /// Forward kinematics: every real assembly mode of the platform for active joint angles.
    Fk(cmd_fk::Args),
    /// Velocity and acceleration analysis: joint rates from task rates, or the reverse.
    Velocity(cmd_velocity::Args),
    /// Workspace, joint limits and singularity maps: where the machine can go.
    Workspace(cmd_workspace::Args),
    /// Inverse dynamics: actuator torques of task-space states (CSV file or one state).
    Dynamics(cmd_dynamics::Args),
    /// Analyse a trajectory: samples CSV, torques by both methods, plots and key frames.
    Trajectory(cmd_trajectory::Args),
    /// Forward dynamics of a trajectory: open loop from torques, or computed-torque/PD control.
    Simulate(cmd_simulate::Args),
    /// Write the mechanism as a MuJoCo MJCF model with an assembled keyframe.
    #[command(long_about = cmd_export_mjcf::LONG_ABOUT)]
    ExportMjcf(cmd_export_mjcf::Args),
    /// Design sweeps: Pareto fronts and optimisation of the geometry for a task.
    Design(cmd_design::Args),
    /// The interactive 3-D view of the machine as one offline HTML file.
    View(cmd_view::Args),
    /// Identify the dynamic parameters (base parameters, consistent model) from measurements.
    Identify(cmd_identify::Args),
    /// Design an excitation trajectory for identification (Fourier series, best conditioned).
    Excite(cmd_excite::Args),
    /// Time the library's hot paths on this machine (ns per call, median of batches).
    Bench(cmd_bench::Args),
}

/// What bare `rrs3` prints: the usage line and the commands, one line each (≤ 15 lines).
fn short_usage() -> String {
    use clap::CommandFactory;
    let cli = Cli::command();
    let mut text = String::from(
        "usage: rrs3 [--model FILE] <COMMAND> [OPTIONS]   (details: rrs3 --help, rrs3 <COMMAND> --help)\n",
    );
    for sub in cli.get_subcommands() {
        // `excite` shares the line of `identify`, whose data it plans.
        if sub.get_name() == "excite" {
            continue;
        }
        let about = if sub.get_name() == "identify" {
            "Identify dynamic parameters; rrs3 excite: the motion to measure".to_string()
        } else {
            sub.get_about().map(|a| a.to_string()).unwrap_or_default()
        };
        let mut about = about.trim_end_matches('.').to_string();
        if about.chars().count() > 64 {
            let cut: String = about.chars().take(63).collect();
            about = format!("{}…", &cut[..cut.rfind(' ').unwrap_or(cut.len())]);
        }
        text.push_str(&format!("  {:<12} {about}\n", sub.get_name()));
    }
    text
}

/// Help and version go to stdout as clap writes them; a usage error becomes one line.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        && std::env::args_os().len() <= 1
    {
        say(short_usage().trim_end());
        return ExitCode::from(2);
    }
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    let text = e.render().to_string();
    // The message runs up to the first blank line; the rest is clap's usage block.
    let message: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let message = message.join(" ");
    let message = message.strip_prefix("error: ").unwrap_or(&message);
    say(&format!("rrs3: usage error: {message} (see rrs3 --help)"));
    ExitCode::from(2)
}

/// Writes one line to standard error, ignoring a failure to write it (a full or closed
/// standard error must not turn an error into a crash).
pub(crate) fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// The operating system's reason when a panic is the one `print!` raises because standard
/// output cannot be written (a full disk, a closed pipe); `None` for any other panic.
fn stdout_failure(message: &str) -> Option<&str> {
    message.strip_prefix("failed printing to stdout: ")
}

/// The text of a panic's payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_default()
}

/// The command line parsed with negative numbers accepted as values after a space in every
/// command (`--rate -5` reaches the range check of --rate, as `--rate=-5` does).
fn parse_cli() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let command = Cli::command().mut_subcommands(|s| s.allow_negative_numbers(true));
    Cli::from_arg_matches(&command.try_get_matches()?)
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        let msg = panic_text(info.payload());
        match stdout_failure(&msg) {
            Some(reason) => say(&format!(
                "rrs3: error: cannot write to standard output: {reason}"
            )),
            None => say(&format!(
                "rrs3: internal error: {msg} (please report this with the command line)"
            )),
        }
    }));
    let cli = match parse_cli() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    // A failure to write standard output unwinds from `print!`: its line is said by the hook,
    // the outputs being written are dropped on the way (no half-written file is kept), and the
    // exit code is that of any other error.
    let result = match std::panic::catch_unwind(|| run(cli)) {
        Ok(result) => result,
        Err(payload) if stdout_failure(&panic_text(payload.as_ref())).is_some() => {
            return ExitCode::from(2)
        }
        Err(payload) => std::panic::resume_unwind(payload),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            say(&format!("rrs3: error: {}", common::one_line(&e)));
            ExitCode::from(2)
        }
    }
}

/// Runs the command of `cli` on its model.
fn run(cli: Cli) -> anyhow::Result<()> {
    common::load_model(cli.model.as_deref()).and_then(|model| match cli.command {
        Command::Model(a) => cmd_model::run(&model, a),
        Command::Ik(a) => cmd_ik::run(&model, a),
        Command::Velocity(a) => cmd_velocity::run(&model, a),
        Command::Workspace(a) => cmd_workspace::run(&model, a),
        Command::Dynamics(a) => cmd_dynamics::run(&model, a),
        Command::Trajectory(a) => cmd_trajectory::run(&model, a),
        Command::Paper(a) => cmd_paper::run(&model, a),
        Command::Simulate(a) => cmd_simulate::run(&model, a),
        Command::Fk(a) => cmd_fk::run(&model, a),
        Command::Design(a) => cmd_design::run(&model, a),
        Command::Bench(a) => cmd_bench::run(&model, a),
        Command::View(a) => cmd_view::run(&model, a),
        Command::Identify(a) => cmd_identify::run(&model, a),
        Command::Excite(a) => cmd_excite::run(&model, a),
        Command::ExportMjcf(a) => cmd_export_mjcf::run(&model, a),
    })
}
