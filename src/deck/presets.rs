//! Embedded presets: `bdem run` with no deck uses `paper`.

/// (name, description, TOML text) of every embedded preset.
pub const PRESETS: &[(&str, &str, &str)] = &[
    (
        "paper",
        "the paper's Table 1 with the project readings and the Fig. 2 micro-parameters (4000 particles)",
        include_str!("presets/paper.toml"),
    ),
    ("small", "a 300-particle version of `paper` for laptops, tests and CI", include_str!("presets/small.toml")),
    (
        "diametral",
        "the diametral (Brazilian) test of a 1000 um disc of the paper's material (about 1300 particles)",
        include_str!("presets/diametral.toml"),
    ),
];

/// The TOML text of a preset, by name.
pub fn preset(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|p| p.0 == name).map(|p| p.2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deck::Deck;

    /// The paper preset spells out exactly the built-in defaults (so a partial deck and
    /// the preset agree) but one: `loading.confinement`, unconfined in the preset (the
    /// reading the paper's figures favour, docs/study/README.md) and confined by default
    /// (every deck written before keeps its meaning and hash); every preset is a valid deck.
    #[test]
    fn paper_preset_equals_defaults_but_confinement_and_all_presets_validate() {
        let mut paper = Deck::from_toml(preset("paper").unwrap()).unwrap();
        assert_eq!(paper.loading.confinement, crate::deck::Confinement::Unconfined);
        paper.loading.confinement = crate::deck::Confinement::Confined;
        assert_eq!(paper, Deck::default());
        for (name, _, text) in PRESETS {
            Deck::from_toml(text).unwrap_or_else(|e| panic!("preset {name}: {e}"));
        }
    }
}
