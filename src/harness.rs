//! What a command loads once for a scenario: the scenario, its catalogue objects and the
//! trial plan; and how a trial's scene is built from them.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use crate::assets::Catalog;
use crate::error::InputError;
use crate::scenario::{LoadedScenario, PlanObject, TrialPlan, make_plan};
use crate::scene::{ObjectAsset, Scene, build_scene};

/// A scenario with everything its trials need, loaded once.
pub struct Harness {
    /// The scenario.
    pub scenario: LoadedScenario,
    /// The seed in force (the scenario's or an override).
    pub seed: u64,
    /// The catalogue.
    pub catalog: Catalog,
    /// The scenario's objects as the scene builds them.
    pub assets: BTreeMap<String, Arc<ObjectAsset>>,
    /// The plan of every trial, in scenario order.
    pub plans: Vec<TrialPlan>,
}

impl Harness {
    /// Loads a scenario, its catalogue and the meshes of its objects, and plans its trials.
    pub fn load(path: &Path, seed: Option<u64>) -> Result<Self, InputError> {
        let scenario = LoadedScenario::load(path)?;
        let seed = seed.unwrap_or(scenario.scenario.seed);
        let catalog = Catalog::load(&scenario.catalog_path())?;
        let mut assets = BTreeMap::new();
        let mut plan_objects = BTreeMap::new();
        for (i, name) in scenario.scenario.objects.set.iter().enumerate() {
            let Some(spec) = catalog.get(name) else {
                return Err(InputError::new(
                    &scenario.path,
                    format!("objects.set[{i}]"),
                    format!("`{name}` is not in the catalogue {}", scenario.catalog_path().display()),
                ));
            };
            let meshes = catalog.load_object(name)?;
            let footprint_radius_m =
                meshes.visual.positions.iter().map(|p| (p.x * p.x + p.y * p.y).sqrt()).fold(0.0, f32::max);
            plan_objects.insert(
                name.clone(),
                PlanObject { footprint_radius_m, names: spec.names.clone(), colour_words: spec.colour_words.clone() },
            );
            assets.insert(
                name.clone(),
                Arc::new(ObjectAsset {
                    name: name.clone(),
                    collision_parts: meshes.collision_parts,
                    visual: Arc::new(meshes.visual),
                    material: spec.material,
                    mass_kg: spec.mass_kg,
                    friction: spec.friction,
                    restitution: spec.restitution,
                }),
            );
        }
        let plans = make_plan(&scenario, &plan_objects, seed)?;
        Ok(Self { scenario, seed, catalog, assets, plans })
    }

    /// Builds the world of a trial with its objects at their drop poses (not yet settled).
    pub fn build_scene(&self, plan: &TrialPlan) -> Scene {
        let s = &self.scenario.scenario;
        let objects: Vec<_> = plan.placements.iter().map(|p| (self.assets[&p.object].clone(), p.clone())).collect();
        build_scene(&s.physics, &s.table, &objects, s.placement.drop_height_m, Vec::new())
    }
}
