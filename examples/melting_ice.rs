//! Melting ice (paper Fig. 7): an ice sculpture at −10 °C (a twisted spire, loaded from
//! `assets/meshes/ice_sculpture.obj` as an `IceMesh`) stands on the floor of a tank. Hold
//! the left mouse button to pour 60 °C water where the cursor points and watch it melt
//! away (the paper-sized block scene, `assets/scenes/melting.ron`, runs in `phasefluid run`); right click drops a 5 cm ice cube (−15 °C), which floats in the melt water
//! and melts too. Heat runs 2·10⁴ times faster than physical so it happens in seconds.
//!
//! Controls: left mouse pours, right click drops ice, `V` cycles the view (surface, phase
//! colours, temperature, speed), `B` toggles the heat emitters, `Space` pauses, `R`
//! restarts. The inspector window has the stage timings, masses and sliders.
//!
//! `cargo run --release --features viewer --example melting_ice`, or without a window:
//! `... --example melting_ice -- --headless --frames 600 --out out/melting_ice`.

#[path = "shared/game.rs"]
mod game;

fn main() -> bevy::app::AppExit {
    game::run(game::Example {
        scene: include_str!("../assets/scenes/ice_sculpture.ron"),
        path: "assets/scenes/ice_sculpture.ron",
        pour: Some(333.15),
        ice_drop: Some(0.05),
        timed_drop: None,
        cold: 263.15,
        hot: 333.15,
    })
}
