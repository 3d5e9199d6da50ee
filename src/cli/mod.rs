//! What every subcommand of the command line shares: the option parsers whose refusals
//! speak of "an integer" and "a number" ([`args`]), the exit statuses ([`exit`]) and an
//! error with its causes on one line ([`error_chain`]). Each subcommand's own arguments
//! and printing are beside the code it drives (`deck::args`, `bench::cli`,
//! `validate::cli`, `study::cli`, `calibrate::cli`); `src/main.rs` is the command table.

pub mod args;
pub mod error_chain;
pub mod exit;
