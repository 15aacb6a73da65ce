//! One trial, reading as the data flow: build and settle the scene, perceive, select a
//! reachable grasp, execute it, judge.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::execution::{ArmDriver, ExecutionSettings, execute, plan_grasp};
use crate::harness::Harness;
use crate::judge::{Evidence, FailureKind, Verdict};
use crate::perception::grasp::Grasp;
use crate::perception::grasp::analytic::{
    AnalyticParams, CloudObservation, ObservedCheck, PreparedCloud, analytic_grasps, prepare_cloud,
};
use crate::perception::grasp::free_space::DepthView;
use crate::perception::grasp::oracle::{OracleParams, oracle_grasps};
use crate::report::{PhaseRecord, TrialRecord};
use crate::rng::{Stream, trial_rng};
use crate::scenario::TrialPlan;
use crate::scene::view::render_scene;
use crate::scene::{Scene, settle};
use crate::selection::{
    NmsSettings, SelectionCounts, TargetRegion, dilate_mask, first_reachable, mask_box, on_target_free_unique,
};
use crate::sensor::{Camera, Frame, PointCloud, RayGrid, Renderer};

/// Where the target's mask comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Grounding {
    /// The paper's vision-language model on the rendered RGB image.
    Learned,
    /// The ground-truth mask of the target.
    Oracle,
}

/// Where grasp candidates come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum GraspSource {
    /// The paper's grasp model on the observed point cloud.
    Learned,
    /// A classical antipodal sampler on the observed point cloud.
    Analytic,
    /// Force-closure grasps on the target's true mesh.
    Oracle,
}

impl Grounding {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Grounding::Learned => "learned",
            Grounding::Oracle => "oracle",
        }
    }
}

impl GraspSource {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            GraspSource::Learned => "learned",
            GraspSource::Analytic => "analytic",
            GraspSource::Oracle => "oracle",
        }
    }
}

/// The perception a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Perception {
    /// Grounding.
    pub grounding: Grounding,
    /// Grasp detection.
    pub grasps: GraspSource,
}

/// Observes a trial as it runs (for traces): the plan, the settled scene, the camera's frame,
/// the candidate grasps and the chosen one, every physics step of the execution, and the record.
///
/// Every hook has an empty default, so an observer implements only what it records. The hooks
/// come in the order of the trial; a trial that ends early (nothing in view, no grasp) skips the
/// later ones, but [`TrialObserver::finished`] always comes last.
pub trait TrialObserver {
    /// Before anything is built: the trial's plan (target, distractors, instruction).
    fn started(&mut self, _plan: &TrialPlan) {}
    /// After settling, before anything moves.
    fn settled(&mut self, _scene: &Scene, _driver: &ArmDriver) {}
    /// The camera's frame at the observation pose (with sensor noise) and the camera.
    fn observed(&mut self, _frame: &Frame, _camera: &Camera) {}
    /// The grounding's result in the camera frame: the target's box `[x0, y0, x1, y1]` and
    /// mask (row-major) in frame pixels, `width` wide, and the name of the object it picked.
    fn grounded(&mut self, _box_px: [f32; 4], _mask: &[bool], _width: usize, _picked: Option<&str>) {}
    /// The candidates on the target and the index of the one executed.
    fn grasps(&mut self, _candidates: &[Grasp], _chosen: Option<usize>) {}
    /// After every physics step of the execution.
    fn step(&mut self, _scene: &Scene, _driver: &ArmDriver, _phase: &str) {}
    /// The finished record (the outcome), once, at the end; also for a trial that raised, when
    /// its caller catches the panic (see `graspbench run`).
    fn finished(&mut self, _record: &TrialRecord) {}
}

/// An observer that records nothing.
pub struct NoObserver;

impl TrialObserver for NoObserver {}

/// Runs one trial and records it. Errors inside the trial become an `error` outcome.
pub fn run_trial(
    harness: &Harness,
    plan: &TrialPlan,
    perception: Perception,
    observer: &mut dyn TrialObserver,
) -> TrialRecord {
    let start = Instant::now();
    observer.started(plan);
    let mut timings = BTreeMap::new();
    let mut record = unfinished_record(plan, perception);
    let verdict = trial_body(harness, plan, perception, observer, &mut record, &mut timings);
    record.success = verdict.success;
    record.failure = verdict.failure;
    record.evidence = verdict.evidence;
    timings.insert("total".into(), ms(start));
    record.timings_ms = timings;
    observer.finished(&record);
    record
}

/// The record of a trial that has not run yet: the plan and the perception, no outcome.
pub fn unfinished_record(plan: &TrialPlan, perception: Perception) -> TrialRecord {
    TrialRecord {
        index: plan.index,
        group: plan.group.clone(),
        trial_in_group: plan.trial_in_group,
        target: plan.target.clone(),
        distractors: plan.distractors.clone(),
        instruction: plan.instruction.clone(),
        seed: plan.seed,
        grounding: perception.grounding.name().into(),
        grasps: perception.grasps.name().into(),
        success: false,
        failure: None,
        evidence: Evidence::default(),
        candidates: 0,
        chosen_grasp: None,
        phases: Vec::new(),
        selection: SelectionCounts::default(),
        timings_ms: BTreeMap::new(),
    }
}

/// What the cloud-based detectors see (rule 4): the noisy cloud, the grounded mask, the camera.
fn cloud_observation<'a>(
    cloud: &'a PointCloud,
    mask: &'a [bool],
    camera: &'a Camera,
    frame: &'a Frame,
) -> CloudObservation<'a> {
    CloudObservation {
        cloud,
        target_mask: Some(mask),
        viewpoint: camera.position(),
        depth: Some(DepthView { camera, depth_m: &frame.depth_m }),
    }
}

/// The analytic detector's settings under a scenario's motion limits.
fn analytic_params(motion: &crate::scenario::spec::Motion) -> AnalyticParams {
    AnalyticParams { pregrasp_m: motion.pregrasp_m, max_tilt_deg: motion.max_approach_tilt_deg, ..Default::default() }
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

fn error(detail: String) -> Verdict {
    Verdict::failure(FailureKind::Error, Evidence { detail: Some(detail), ..Default::default() })
}

fn trial_body(
    harness: &Harness,
    plan: &TrialPlan,
    perception: Perception,
    observer: &mut dyn TrialObserver,
    record: &mut TrialRecord,
    timings: &mut BTreeMap<String, f64>,
) -> Verdict {
    let s = &harness.scenario.scenario;
    let t = Instant::now();
    let mut scene = harness.build_scene(plan);
    let report = settle(&mut scene, s.placement.settle_max_s, &s.placement);
    timings.insert("settle".into(), ms(t));
    record.phases.push(PhaseRecord { name: "settle".into(), start_s: 0.0, end_s: scene.time_s });
    if !report.ok() {
        return error(format!("the scene did not settle: {}", report.problems()));
    }
    let mut driver = ArmDriver::new(&harness.robot, &scene, harness.world_from_base, harness.q_observe);
    observer.settled(&scene, &driver);

    // Observation: the eye-in-hand camera's RGB-D frame, with the sensor noise of the scenario.
    let t = Instant::now();
    let camera = match s.camera.camera(driver.world_from_camera(&harness.q_observe)) {
        Ok(c) => c,
        Err(e) => return error(format!("camera: {e:?}")),
    };
    let view = render_scene(&scene, &harness.meshes, s.camera.lighting);
    let mut noise_rng = trial_rng(harness.seed, plan.index as u64, Stream::SensorNoise);
    let frame = Renderer::new().capture(&view, &camera, &s.camera.noise, &mut noise_rng);
    timings.insert("render".into(), ms(t));
    observer.observed(&frame, &camera);

    // Grounding: which object the instruction means, and its mask in the image.
    let (target, target_mask, target_box) = match perception.grounding {
        Grounding::Oracle => {
            // The ground-truth mask of the target; a target the camera does not see is not found.
            let target = scene.object_index(&plan.target).expect("the plan's target is in the scene");
            let id = scene.objects[target].instance_id;
            let mask: Vec<bool> = frame.seg.iter().map(|&s| s == id).collect();
            if !mask.contains(&true) {
                return Verdict::failure(
                    FailureKind::NoTarget,
                    Evidence {
                        phase: Some("grounding".into()),
                        detail: Some("the target is not in view".into()),
                        ..Default::default()
                    },
                );
            }
            let box_px = mask_box(&mask, frame.width).unwrap_or([0.0; 4]);
            observer.grounded(box_px, &mask, frame.width as usize, Some(&plan.target));
            (target, mask, box_px)
        }
        Grounding::Learned => match learned_target(harness, &scene, &frame, &plan.instruction, observer, timings) {
            Ok(LearnedPick::Object(i, mask, box_px)) => (i, mask, box_px),
            Ok(LearnedPick::Nothing(detail)) => {
                return Verdict::failure(
                    FailureKind::NoTarget,
                    Evidence { phase: Some("grounding".into()), detail: Some(detail), ..Default::default() },
                );
            }
            Err(e) => return error(format!("grounding: {e}")),
        },
    };
    let true_target = scene.object_index(&plan.target).expect("the plan's target is in the scene");

    // Grasp detection on the target.
    let t = Instant::now();
    let cloud = match perception.grasps {
        GraspSource::Analytic | GraspSource::Learned => {
            PointCloud::from_depth(&RayGrid::new(&camera.intrinsics), &frame.depth_m, &camera.world_from_camera)
        }
        GraspSource::Oracle => PointCloud::new(),
    };
    // The cloud checks' settings (the analytic detector's), and the observed cloud prepared
    // for the selection's collision step (learned grasps only).
    let cloud_params = analytic_params(&s.motion);
    let mut observed: Option<PreparedCloud> = None;
    let candidates: Vec<Grasp> = match perception.grasps {
        GraspSource::Oracle => {
            let mut rng = trial_rng(harness.seed, plan.index as u64, Stream::Perception);
            let params = OracleParams {
                pregrasp_m: s.motion.pregrasp_m,
                max_tilt_deg: s.motion.max_approach_tilt_deg,
                ..Default::default()
            };
            oracle_grasps(&scene, target, &harness.gripper, &params, &mut rng)
        }
        GraspSource::Analytic => {
            // The observed cloud only (rule 4): the noisy depth, the camera and the mask.
            let mut rng = trial_rng(harness.seed, plan.index as u64, Stream::Perception);
            let observation = cloud_observation(&cloud, &target_mask, &camera, &frame);
            analytic_grasps(&observation, &harness.gripper, &cloud_params, &mut rng)
        }
        GraspSource::Learned => {
            let Some(detector) = harness.learned_grasps.as_deref() else {
                return error("grasps `learned`: no model loaded (graspbench run loads it)".into());
            };
            let mut rng = trial_rng(harness.seed, plan.index as u64, Stream::Perception);
            let detection = match detector.detect(&cloud, &mut rng) {
                Ok(d) => d,
                Err(e) => return error(format!("learned grasps: {e:#}")),
            };
            // The scene's grasps the arm can come down to; the selection keeps those on the
            // target and checks them against the observed cloud.
            let observation = cloud_observation(&cloud, &target_mask, &camera, &frame);
            observed = Some(prepare_cloud(&observation, &cloud_params, &mut rng));
            let max_tilt = s.motion.max_approach_tilt_deg.to_radians().cos();
            detection.grasps.into_iter().filter(|g| -g.approach.z >= max_tilt).collect()
        }
    };
    timings.insert("grasps".into(), ms(t));
    record.candidates = candidates.len();
    if candidates.is_empty() {
        observer.grasps(&candidates, None);
        return Verdict::failure(FailureKind::NoGrasp, Evidence { phase: Some("grasps".into()), ..Default::default() });
    }

    // Selection (the paper's section 3.4, step 4): the candidates whose centre is on the
    // target's mask, collisions, pose NMS, the best the arm can reach. The oracle's grasps are
    // collision-free against the true scene and the analytic detector checks the observed
    // cloud itself, so only the learned detector's are checked here.
    let t = Instant::now();
    let velocity_scale = s.robot.velocity_scale as f64;
    let region = TargetRegion { mask: &target_mask, box_px: Some(target_box) };
    let mut counts = SelectionCounts::default();
    let check = observed.as_ref().map(|p| ObservedCheck::new(p, &harness.gripper, &cloud_params));
    let collides = |g: &Grasp| check.as_ref().is_some_and(|c| c.rejects(g));
    let ranked = on_target_free_unique(&candidates, &camera, &region, &collides, NmsSettings::default(), &mut counts);
    let mut planning_ms = 0.0;
    let chosen = first_reachable(
        &ranked,
        |g| {
            let t = Instant::now();
            let planned = plan_grasp(&driver, g, &s.motion, velocity_scale);
            planning_ms += ms(t);
            planned
        },
        &mut counts,
    );
    timings.insert("planning".into(), planning_ms);
    timings.insert("selection".into(), ms(t) - planning_ms);
    record.selection = counts;
    let chosen_in_candidates = chosen.as_ref().ok().and_then(|(i, _)| candidates.iter().position(|c| *c == ranked[*i]));
    observer.grasps(&candidates, chosen_in_candidates);
    let planned = match chosen {
        Ok((_, planned)) => planned,
        Err(None) => {
            return Verdict::failure(
                FailureKind::NoGrasp,
                Evidence {
                    phase: Some("selection".into()),
                    detail: Some(format!(
                        "none of {} candidates is on the target's mask and collision-free ({} off the mask, {} colliding)",
                        counts.candidates, counts.off_target, counts.colliding
                    )),
                    ..Default::default()
                },
            );
        }
        Err(Some(e)) => {
            return Verdict::failure(
                FailureKind::Unreachable,
                Evidence {
                    phase: Some(e.motion.into()),
                    detail: Some(format!("none of {} grasps is reachable; the best: {}", counts.unreachable, e.reason)),
                    ..Default::default()
                },
            );
        }
    };
    record.chosen_grasp = Some(planned.grasp);

    // Execution and judgement.
    let t = Instant::now();
    let mut on_step = |scene: &Scene, driver: &ArmDriver, phase: &str| observer.step(scene, driver, phase);
    let settings = ExecutionSettings { gripper: &s.gripper, motion: &s.motion, velocity_scale };
    let execution = execute(&mut scene, &mut driver, target, &planned, settings, &mut on_step);
    timings.insert("physics".into(), ms(t));
    record.phases.extend(execution.phases);
    if target != true_target {
        // The grounding picked another object and the grasp went to it: whatever became of
        // that grasp, the instruction's object was not the one grasped.
        let picked = scene.objects[target].asset.name.clone();
        let outcome = execution.verdict.failure.map(|f| f.name().to_string()).unwrap_or_else(|| "lifted".into());
        let mut evidence = execution.verdict.evidence;
        evidence.phase = Some("grounding".into());
        evidence.detail =
            Some(format!("grounding picked `{picked}`, not `{}`; the grasp on it: {outcome}", plan.target));
        return Verdict::failure(FailureKind::WrongObject, evidence);
    }
    execution.verdict
}

// --- Learned grounding (issue 7) ---

/// What the learned grounding picked.
enum LearnedPick {
    /// The scene object under most of the predicted mask, the mask at the frame's size and
    /// the model's box in frame pixels.
    Object(usize, Vec<bool>, [f32; 4]),
    /// Nothing: the mask is empty or lies on no object.
    Nothing(String),
}

/// The paper's vision-language model on the observed RGB and the instruction (nothing else:
/// rule 4). Its mask, scaled to the frame, is what the analytic detector filters the cloud by;
/// the oracle detector needs an object rather than a mask, so the object whose true segment
/// holds most of the predicted mask is handed to it (and to the wrong-object check). That
/// bridge reads the segmentation only to name the object the model picked.
fn learned_target(
    harness: &Harness,
    scene: &Scene,
    frame: &Frame,
    instruction: &str,
    observer: &mut dyn TrialObserver,
    timings: &mut BTreeMap<String, f64>,
) -> anyhow::Result<LearnedPick> {
    use crate::perception::grounding::picked_instance;
    let Some(grounder) = harness.learned_grounder.as_deref() else {
        anyhow::bail!("grounding `learned`: no model loaded (graspbench run loads it)");
    };
    let t = Instant::now();
    let prediction = grounder.predict_frame(&frame.rgb, frame.width as usize, frame.height as usize, instruction)?;
    timings.insert("grounding".into(), ms(t));
    let (width, height) = (frame.width as usize, frame.height as usize);
    // The model's mask comes in cells of its input's pixels and misses the rims of objects by
    // up to a cell or two; an object's points left outside the mask would count as another
    // object between the pads and reject every grasp on it (measured on the smoke scenes: all
    // 600 checked candidates collided). Two input pixels of margin take the rims back in.
    let scale = (width / prediction.width).max(1);
    let mask = dilate_mask(&prediction.mask_at(width, height), frame.width, (2 * scale) as u32);
    let f = (width / prediction.width).max(1) as f32;
    let box_px = prediction.box_px.map(|v| v * f);
    if prediction.mask_pixels() == 0 {
        observer.grounded(box_px, &mask, width, None);
        return Ok(LearnedPick::Nothing("the predicted mask is empty".into()));
    }
    let ids: Vec<u16> = scene.objects.iter().map(|o| o.instance_id).collect();
    let picked = picked_instance(&prediction, &frame.seg, width, &ids)
        .map(|id| ids.iter().position(|&i| i == id).expect("a candidate"));
    observer.grounded(box_px, &mask, width, picked.map(|i| scene.objects[i].asset.name.as_str()));
    Ok(match picked {
        Some(i) => LearnedPick::Object(i, mask, box_px),
        None => LearnedPick::Nothing(format!("the predicted mask ({} px) lies on no object", prediction.mask_pixels())),
    })
}
