//! The `epec` binary: parse the command line and hand over to the library.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    match epec::cli::Cli::try_parse() {
        Ok(cli) => epec::cli::run(cli.command),
        Err(e) => epec::cli::usage_error(e),
    }
}
