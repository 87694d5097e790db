//! Freezing (paper Fig. 8): water just above 0 °C pours onto a fixed block of cold ice held
//! cold from below, and freezes onto it: the ice grows. Particles are coloured by
//! temperature; the panel sets the emitter and poured-water temperatures and the heat time
//! scale, and shows the mass of water and ice.
//!
//! Run with `cargo run --release --features viewer --example freezing`.

#[path = "shared/ice_scene.rs"]
mod ice_scene;

fn main() {
    ice_scene::run(ice_scene::Example {
        scene: include_str!("../assets/scenes/freezing.ron"),
        path: "assets/scenes/freezing.ron",
        cold: 243.15,
        hot: 283.15,
    });
}
