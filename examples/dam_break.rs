//! Dam break: a column of water collapses in a tank, drawn as a continuous translucent
//! surface extracted on the GPU. The inspector window shows the particle count and the GPU
//! time of every stage, and switches the view to particles coloured by speed.
//!
//! Controls: `V` cycles the view (surface, phase colours, temperature, speed), `Space`
//! pauses, `R` restarts the scene.
//!
//! `cargo run --release --features viewer --example dam_break`, or without a window:
//! `... --example dam_break -- --headless --frames 600 --out out/dam_break`.

#[path = "shared/game.rs"]
mod game;

fn main() -> bevy::app::AppExit {
    game::run(game::Example {
        scene: include_str!("../assets/scenes/dam_break.ron"),
        path: "assets/scenes/dam_break.ron",
        pour: None,
        ice_drop: None,
        timed_drop: None,
        cold: 283.15,
        hot: 303.15,
    })
}
