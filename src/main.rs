use clap::Parser;

fn main() -> std::process::ExitCode {
    safeflight::cli::main_with(safeflight::cli::Cli::parse())
}
