//! `behave`: one command-line tool for the whole BEHAVE pipeline.
//!
//! Each subcommand lives in its own `cmd_*.rs` module and calls into the pipeline crates;
//! this file only parses arguments, sets up logging and maps errors to exit codes.

use clap::{Parser, Subcommand};

mod cmd_body;
mod cmd_data;
mod cmd_demo;
mod cmd_eval;
mod cmd_experiment;
mod cmd_export;
mod cmd_net;
mod cmd_synth;
mod cmd_track;
mod cmd_view;
mod config_toml;
mod experiment;
mod limits;
mod manifest;
mod models;
mod pred_contacts;
mod select;

/// Track people, the objects they handle and their contacts from multi-view RGB-D captures (BEHAVE, CVPR 2022).
#[derive(Parser, Debug)]
#[command(name = "behave", version, about, long_about = None)]
struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace). `RUST_LOG` overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true, help_heading = "Global options")]
    verbose: u8,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, global = true, help_heading = "Global options",
          value_parser = limits::usize_in(1, limits::MAX_THREADS))]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a small capture, track it, evaluate it and render pictures (the README's main job).
    Demo(cmd_demo::Args),
    /// Body models: info, export, pose, and building the open default body.
    Body(cmd_body::BodyArgs),
    /// Simulate BEHAVE-format captures with exact ground truth.
    Synth(cmd_synth::SynthArgs),
    /// Summarise a dataset: sequences, frames, cameras, objects, and what is missing or malformed.
    Info(cmd_data::InfoArgs),
    /// Lift masked RGB-D to fused human and object point clouds.
    Lift(cmd_data::LiftArgs),
    /// Annotate human-object contacts on the fits (BEHAVE's 2 cm rule).
    Contacts(cmd_data::ContactsArgs),
    /// Track the body and object through sequences.
    Track(cmd_track::TrackArgs),
    /// Score predictions against ground truth (BEHAVE / CHORE / window protocols).
    Eval(cmd_eval::EvalArgs),
    /// Reproduce the paper's Table 1 and ablations with paired significance tests.
    Experiment(cmd_experiment::ExperimentArgs),
    /// Draw predictions over the camera images.
    Render(cmd_eval::RenderArgs),
    /// Plot evaluation JSONs (per-frame curves, per-object bars, error CDFs; methods side by side).
    Plot(cmd_eval::PlotArgs),
    /// Export a sequence's predicted and ground-truth meshes for 3D viewers (glTF `.glb`).
    View(cmd_view::ViewArgs),
    /// Export a `behave track` output to the CHORE / VisTracker / BEHAVE-challenge layouts.
    Export(cmd_export::ExportArgs),
    /// Import CHORE / VisTracker / challenge outputs into BEHAVE's layout for `behave eval`.
    Import(cmd_export::ImportArgs),
    /// Train the network.
    Train(cmd_net::TrainArgs),
    /// Run the network on one frame and write its predictions for inspection.
    Predict(cmd_net::PredictArgs),
}

fn init_logging(verbose: u8) {
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    // Colour only on a terminal, and never with NO_COLOR set (https://no-color.org).
    let ansi = behave_jobs::progress::colour_allowed();
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(ansi)
        .with_writer(std::io::stderr)
        .init();
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    init_logging(cli.verbose);
    if let Some(n) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n).build_global()
    {
        eprintln!("error: cannot set up {n} threads: {e}");
        return std::process::ExitCode::from(2);
    }
    let result = match cli.command {
        Command::Demo(a) => cmd_demo::run(a),
        Command::Body(a) => cmd_body::run_body(a),
        Command::Synth(a) => cmd_synth::run_synth(a),
        Command::Info(a) => cmd_data::run_info(a),
        Command::Lift(a) => cmd_data::run_lift(a),
        Command::Contacts(a) => cmd_data::run_contacts(a),
        Command::Track(a) => cmd_track::run_track(a),
        Command::Eval(a) => cmd_eval::run_eval(a),
        Command::Experiment(a) => cmd_experiment::run(a),
        Command::Render(a) => cmd_eval::run_render(a),
        Command::Plot(a) => cmd_eval::run_plot(a),
        Command::View(a) => cmd_view::run_view(a),
        Command::Export(a) => cmd_export::run_export(a),
        Command::Import(a) => cmd_export::run_import(a),
        Command::Train(a) => cmd_net::run_train(a),
        Command::Predict(a) => cmd_net::run_predict(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
