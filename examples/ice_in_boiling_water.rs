//! Ice in boiling water (paper Fig. 9): a pot boils on a burner (its bottom wall held at
//! 250 °C); at 1.5 s a 6 cm block of ice at −15 °C drops in and melts. Vapour condenses back
//! wherever the melt water has cooled the pot below the boiling point. With heat this fast
//! the block melts within half a second of reaching the water, and the boil only dips while
//! it does (measured in docs/GAS.md, `validate ice-in-boiling`); turn the burner down (`↓`) or
//! off (`B`), and the bubbles stop reaching the surface; turn it back on and the pot boils
//! again. The water holds no dissolved air here, so every bubble is vapour. Heat runs 5·10³
//! times faster than physical (`assets/scenes/ice_in_boiling_water.ron`).
//!
//! Controls: as `boiling_pot` (`↑`/`↓` the burner, `B` off and on, right click drops another
//! 4 cm cube, `V` the view, `Space` pauses, `R` restarts and drops the block again at 1.5 s). The
//! inspector shows the vapour made and condensed back, and whether the pot boils.
//!
//! `cargo run --release --features viewer --example ice_in_boiling_water`, or without a
//! window: `... --example ice_in_boiling_water -- --headless --frames 300 --out out/ice`.

#[path = "shared/game.rs"]
mod game;

fn main() -> bevy::app::AppExit {
    game::run(game::Example {
        scene: include_str!("../assets/scenes/ice_in_boiling_water.ron"),
        path: "assets/scenes/ice_in_boiling_water.ron",
        pour: None,
        ice_drop: Some(0.04),
        timed_drop: Some((1.5, 0.06)),
        cold: 273.15,
        hot: 373.15,
    })
}
