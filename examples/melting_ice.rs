//! Melting (paper Fig. 7): hot water pours onto a fixed block of ice, which melts away
//! gradually. Particles are coloured by temperature; the panel sets the poured water's
//! temperature and the heat time scale, and shows the mass of water and ice.
//!
//! Run with `cargo run --release --features viewer --example melting_ice`.

#[path = "shared/ice_scene.rs"]
mod ice_scene;

fn main() {
    ice_scene::run(ice_scene::Example {
        scene: include_str!("../assets/scenes/melting.ron"),
        path: "assets/scenes/melting.ron",
        cold: 268.15,
        hot: 333.15,
    });
}
