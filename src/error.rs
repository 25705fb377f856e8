//! CLI errors and their exit codes (ARCHITECTURE.md §3: 2 on bad input).

use std::fmt;

/// An error that ends a subcommand.
#[derive(Debug)]
pub enum CliError {
    /// Bad input from the user (file, field, value): exit code 2.
    Input(String),
    /// Anything else (I/O failure, solver blow-up): exit code 1.
    Failed(String),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}

/// Result of a subcommand.
pub type CliResult = Result<(), CliError>;
