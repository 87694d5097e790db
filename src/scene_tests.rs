//! Unit tests of the scene format (`src/scene.rs`): parsing, validation errors that name
//! their field, and the shipped scenes.

use super::*;

const OK: &str = "(domain: (size: (1.0, 0.5, 0.5), resolution: (16, 8, 8), capacity: 10000),
    bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.5, 0.25, 0.5))])";

#[test]
fn parses_a_valid_scene() {
    let s = FluidScene::from_ron(OK, "ok.ron").expect("valid scene");
    assert_eq!(s.bodies.len(), 1);
    assert_eq!(s.fluid_domain().unwrap().resolution, UVec3::new(16, 8, 8));
}

#[test]
fn malformed_ron_gives_line_and_column() {
    let text = "(domain: (size: (1.0, 0.5, 0.5),\n  resolution: (16, 8, 8) capacity: 10),)";
    match FluidScene::from_ron(text, "bad.ron") {
        Err(SceneError::Parse {
            line, column, path, ..
        }) => {
            assert_eq!(path, "bad.ron");
            assert_eq!(line, 2);
            assert!(column > 1);
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn field_of(text: &str) -> String {
    match FluidScene::from_ron(text, "t.ron") {
        Err(SceneError::Invalid { field, .. }) => field,
        other => panic!("expected a validation error, got {other:?}"),
    }
}

#[test]
fn non_physical_values_name_the_field() {
    assert!(field_of(&OK.replace("(16, 8, 8)", "(0, 8, 8)")).contains("resolution"));
    assert!(
        field_of(&OK.replace(
            "capacity: 10000)",
            "capacity: 10000), solver: (frame_dt: 0.0)"
        ))
        .contains("frame_dt")
    );
    assert!(
        field_of(&OK.replace(
            "max: (0.5, 0.25, 0.5))",
            "max: (0.5, 0.25, 0.5), temperature: NaN)"
        ))
        .contains("temperature")
    );
    assert_eq!(
        field_of(&OK.replace("max: (0.5, 0.25, 0.5)", "max: (0.5, 0.75, 0.5)")),
        "bodies[0]"
    );
    assert!(
        field_of(&OK.replace(
            "capacity: 10000)",
            "capacity: 10000), solver: (frame_dt: -1.0)"
        ))
        .contains("frame_dt")
    );
    // out of range, each refused by its own name: passes 1..=4; over-relaxation of 2 or more
    // would not converge, and NaN is refused too
    let solver_bad = [
        ("density_passes", "0"),
        ("density_passes", "5"),
        ("density_relaxation", "2.0"),
        ("density_relaxation", "-0.5"),
        ("density_relaxation", "NaN"),
    ];
    for (field, bad) in solver_bad {
        let text = OK.replace(
            "capacity: 10000)",
            &format!("capacity: 10000), solver: ({field}: {bad})"),
        );
        assert!(field_of(&text).contains(field), "{field}: {bad}");
    }
    // a lattice jitter beyond half the spacing (or NaN) would stack particles
    for bad in ["0.6", "-0.1", "NaN"] {
        assert_eq!(
            field_of(&OK.replace(
                "max: (0.5, 0.25, 0.5))",
                &format!("max: (0.5, 0.25, 0.5), jitter: {bad})")
            )),
            "bodies[0].jitter"
        );
    }
    let s = FluidScene::from_ron(
        &OK.replace(
            "max: (0.5, 0.25, 0.5))",
            "max: (0.5, 0.25, 0.5), jitter: 0.25)",
        ),
        "t.ron",
    )
    .expect("a quarter-spacing jitter is valid");
    assert_eq!(s.spawners()[0].1.jitter, 0.25);
}

#[test]
fn thermal_buoyancy_parses_and_refuses_a_bad_coefficient() {
    let with = |b: &str| {
        OK.replace(
            "capacity: 10000)",
            &format!("capacity: 10000, materials: (thermal_buoyancy: Some({b})))"),
        )
    };
    let s = FluidScene::from_ron(&with("Water"), "t.ron").expect("water's law is valid");
    assert_eq!(
        s.domain.materials.thermal_buoyancy,
        Some(crate::heat::buoyancy::ThermalBuoyancy::Water)
    );
    FluidScene::from_ron(&with("Linear(expansion: 2.07e-4)"), "t.ron")
        .expect("a linear law is valid");
    for bad in ["NaN", "-1e-4", "0.5"] {
        let f = field_of(&with(&format!("Linear(expansion: {bad})")));
        assert!(f.contains("materials"), "{bad}: {f}");
    }
}

#[test]
fn shipped_scenes_are_valid() {
    for f in [
        "assets/scenes/dam_break.ron",
        "assets/scenes/tank_at_rest.ron",
        "assets/scenes/melting.ron",
        "assets/scenes/freezing.ron",
        "assets/scenes/ice_sculpture.ron",
        "assets/scenes/bubbles.ron",
        "assets/scenes/paper/subgrid_bubbles.ron",
        "assets/scenes/paper/three_phase.ron",
        "assets/scenes/convection.ron",
    ] {
        FluidScene::from_file(f).unwrap_or_else(|e| panic!("{e}"));
    }
}
