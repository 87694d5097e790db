//! The boiling pot (paper Fig. 6): a pot of water at 20 °C on a burner (its bottom wall held at
//! 250 °C). The water carries dissolved air and gives it up as it warms, so bubbles grow on the
//! pot's walls first; then the bottom reaches the boiling point and vapour bubbles rise and
//! burst at the surface. Drop ice into it (right click) and watch it melt. Heat runs 5·10³
//! times faster than physical, so the pot heats in seconds (`assets/scenes/boiling_pot.ron`).
//!
//! Controls: `↑`/`↓` turn the burner up and down by 10 K, `B` switches it off and on, right
//! click drops a 3 cm ice cube (−15 °C), `V` cycles the view (surface, phase colours,
//! temperature, speed), `Space` pauses, `R` restarts. The inspector window shows the
//! temperature, the dissolved and released air, the vapour made and whether the pot boils.
//!
//! `cargo run --release --features viewer --example boiling_pot`, or without a window:
//! `... --example boiling_pot -- --headless --frames 600 --out out/boiling_pot`.

#[path = "shared/game.rs"]
mod game;

fn main() -> bevy::app::AppExit {
    game::run(game::Example {
        scene: include_str!("../assets/scenes/boiling_pot.ron"),
        path: "assets/scenes/boiling_pot.ron",
        pour: None,
        ice_drop: Some(0.03),
        timed_drop: None,
        cold: 293.15,
        hot: 373.15,
    })
}
