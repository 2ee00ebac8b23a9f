//! One module per subcommand; each turns library results into output and exit codes.
//! `output` and `progress` are shared by all of them.

pub mod analyze;
pub mod fis;
pub mod output;
pub mod progress;
pub mod rig;
