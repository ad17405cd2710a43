//! Cases: the TOML description of a run ([`schema`]), its loading with `--set` overrides
//! ([`load`]), resolution and checks before the run ([`resolve`]), and the run itself,
//! where the case is matched once to a monomorphised simulation ([`run`]), from the beginning or
//! from a checkpoint ([`start`]).

pub mod container;
pub mod execute;
pub mod load;
pub mod memory;
pub mod resolve;
pub mod run;
pub mod schema;
pub mod start;

pub use execute::{Executed, execute, read_checkpoint, resume, resume_checkpoint};
pub use load::{LoadedCase, apply_override, case_from_table, load_case_file, load_case_str};
pub use resolve::{CheckReport, GivenState, Readers, Resolved};
pub use run::{RunOutcome, law_name, resume_resolved, run_header, run_resolved};
pub use schema::*;
pub use start::Start;
