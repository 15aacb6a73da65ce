//! Scenes of the paper's scenario: dropped, settled, grasped by the oracle.

use std::path::Path;

use graspbench::harness::Harness;
use graspbench::scenario::select_trials;
use graspbench::scene::settle;
use graspbench::trial::{GraspSource, Grounding, NoObserver, Perception, run_trial};

#[test]
fn paper_scenes_settle_on_the_table() {
    let h = Harness::load(Path::new("scenarios/paper-table4.toml"), None).unwrap();
    let s = &h.scenario.scenario;
    // Every 12th scene: ten of them, two per group on average; the command checks all.
    for i in (0..h.plans.len()).step_by(12) {
        let mut scene = h.build_scene(&h.plans[i]);
        let report = settle(&mut scene, s.placement.settle_max_s, &s.placement);
        assert!(report.ok(), "trial {i}: {}", report.problems());
        for o in &report.objects {
            assert!(o.penetration_m <= 0.002 && o.lowest_z_m.abs() < 0.002, "trial {i}: {o:?}");
        }
    }
}

#[test]
fn each_paper_object_alone_is_lifted_by_a_top_down_oracle_grasp() {
    let h = Harness::load(Path::new("scenarios/single-objects.toml"), None).unwrap();
    let perception = Perception { grounding: Grounding::Oracle, grasps: GraspSource::Oracle };
    for i in select_trials(&h.plans, Some(6), None) {
        let r = run_trial(&h, &h.plans[i], perception, &mut NoObserver);
        assert!(r.success, "{}: {:?} {:?}", r.target, r.failure, r.evidence);
        let g = r.chosen_grasp.unwrap();
        assert!(-g.approach.z > 15f32.to_radians().cos(), "{}: near top-down", r.target);
        assert!(r.evidence.final_height_m.unwrap() >= 0.10);
    }
}
