//! The `icpreview` command: a thin shell over the library.
//!
//! - no subcommand: the interactive viewer on the built-in Cornell box;
//! - `view`: the interactive viewer on any scene (see [`app`]);
//! - `render`, `bench`, `compare`, `reference`: see [`cli`].

#[cfg(feature = "gui")]
mod app;
mod cli;

use clap::Parser;

fn main() {
    if let Err(e) = cli::run(cli::Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
