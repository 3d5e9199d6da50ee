//! The deck options of the command line ([`DeckArgs`]) and the deck they name
//! ([`load_deck`]), for every subcommand that runs a deck.

use super::presets::{preset, PRESETS};
use super::Deck;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

/// The preset run when neither `--deck` nor `--preset` is given.
pub const DEFAULT_PRESET: &str = "paper";

#[derive(Args)]
/// The deck options every subcommand that runs a deck takes (`--deck`, `--preset`,
/// `--set`, `--seed`).
pub struct DeckArgs {
    /// Deck file (TOML, version = 1). Without it the `--preset` is used.
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub deck: Option<PathBuf>,
    /// Embedded preset to run (default: paper); not with --deck, which names the whole
    /// deck (a deck file starts from the paper preset and names what it changes).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Override a key: --set contact.mu=0.3 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed of radii and positions (overrides sample.seed).
    #[arg(value_parser = crate::cli::args::integer::<u64>, long)]
    pub seed: Option<u64>,
}

/// The deck of `a`: the file or the preset, the `--set` overrides and `--seed`; refused
/// with the file's or preset's name and the key at fault.
pub fn load_deck(a: &DeckArgs) -> Result<Deck> {
    let (text, origin) = match &a.deck {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("cannot read deck {}", p.display()))?,
            p.display().to_string(),
        ),
        None => {
            let name = a.preset.as_deref().unwrap_or(DEFAULT_PRESET);
            match preset(name) {
                Some(t) => (t.to_string(), format!("preset:{name}")),
                None => bail!(
                    "unknown preset `{name}`; known: {}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                ),
            }
        }
    };
    let mut set = a.set.clone();
    if let Some(s) = a.seed {
        set.push(format!("sample.seed={s}"));
    }
    Deck::from_toml_with_overrides(&text, &set).with_context(|| format!("deck {origin} refused"))
}
