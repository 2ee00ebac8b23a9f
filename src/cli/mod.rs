//! One module per subcommand; each turns library results into output and exit codes.

pub mod analyze;
pub mod fis;
pub mod rig;
