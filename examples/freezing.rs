//! Freezing (paper Fig. 8): a block of ice at −30 °C, held cold from below by a −30 °C
//! floor. Hold the left mouse button to pour water just above 0 °C onto it and watch the
//! ice grow where the water lands; `B` switches the cold floor off and on.
//!
//! Controls: left mouse pours, `B` toggles the cold floor, `V` cycles the view (surface,
//! phase colours, temperature, speed), `Space` pauses, `R` restarts. The inspector window
//! has the stage timings, masses and sliders.
//!
//! `cargo run --release --features viewer --example freezing`, or without a window:
//! `... --example freezing -- --headless --frames 600 --out out/freezing`.

#[path = "shared/game.rs"]
mod game;

fn main() -> bevy::app::AppExit {
    game::run(game::Example {
        scene: include_str!("../assets/scenes/freezing.ron"),
        path: "assets/scenes/freezing.ron",
        pour: Some(274.15),
        ice_drop: None,
        timed_drop: None,
        cold: 243.15,
        hot: 283.15,
    })
}
