//! Helpers shared by the GPU test binaries (gpu.rs, ice.rs, gas.rs).
#![allow(dead_code)]

use std::sync::Mutex;

use phasefluid::{scene::FluidScene, validate};

static GPU: Mutex<()> = Mutex::new(());

/// The tests of a binary share one GPU and run one at a time.
pub fn gpu() -> std::sync::MutexGuard<'static, ()> {
    GPU.lock().unwrap_or_else(|e| e.into_inner())
}

/// Every metric of a validation case is within its tolerance.
pub fn assert_all_pass(rep: &validate::CaseReport) {
    for m in &rep.metrics {
        assert!(
            m.pass,
            "{} = {} exceeds {:?} ({})",
            m.metric, m.value, m.tolerance, m.source
        );
    }
}

pub fn scene(text: &str) -> FluidScene {
    FluidScene::from_ron(text, "test.ron").unwrap_or_else(|e| panic!("{e}"))
}
