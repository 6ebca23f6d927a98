//! The `epec` binary: parse the command line and hand over to the library. `serve` and
//! `openapi` run on the HTTP layer; every other command is the command line's own.

use std::process::ExitCode;

use clap::Parser;
use epec::cli::{Command, Output};

fn main() -> ExitCode {
    let command = match epec::cli::Cli::try_parse() {
        Ok(cli) => cli.command,
        Err(e) => return epec::cli::usage_error(e),
    };
    match command {
        Command::Serve(args) => {
            // Held until the service has stopped, so that its last lines are written.
            let _log = epec::cli::serve_logging(args.log_format == "json");
            epec::cli::finish(
                epec::cli::serve_config(args)
                    .and_then(|config| epec::cli::block_on(epec::api::serve(config))),
            )
        }
        Command::Openapi => epec::cli::finish(Ok(Output::Text(epec::api::openapi_yaml()))),
        command => epec::cli::run(command),
    }
}
