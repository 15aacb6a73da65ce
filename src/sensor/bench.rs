//! Render and back-projection benchmarks on the peer scene (shared/peers/README.md), built from
//! primitives, for `graspbench bench render`.
//!
//! The scene: a 1.0 x 0.8 x 0.05 m table with its top at z = 0, two spheres (r 0.037, 0.036), a
//! can (r 0.033, h 0.122), a box 0.115 x 0.06 x 0.038 yawed 30 degrees, all resting at the
//! peers' settled positions; the camera 0.6 m above the table centre looking down, vertical
//! field of view 58 degrees, image up = world +y. The arm variant adds a stand-in for the
//! peers' 15k-triangle KUKA iiwa: capsule links and a gripper reaching from (-0.65, 0, 0) over
//! the table to a flange at about (0.14, 0, 0.31), about 15k triangles in all.

use std::sync::Arc;

pub use crate::bench::markdown_table;
use crate::bench::{BenchRow, time_runs};
use crate::geometry::{Aabb, Material, Texture, TriMesh};
use crate::math::{Pose3, Quat, Vec3};

use super::{
    Camera, Frame, Intrinsics, Lighting, NoiseConfig, NormalOptions, PointCloud, RayGrid, RenderItem, RenderMesh,
    RenderScene, Renderer, apply_noise, estimate_normals, voxel_downsample,
};

/// Instance ids of the peer scene.
pub mod ids {
    /// The table.
    pub const TABLE: u16 = 1;
    /// The first link of the stand-in arm; links and gripper parts count up from it.
    pub const ARM_FIRST: u16 = 2;
    /// The apple (sphere r 0.037).
    pub const APPLE: u16 = 20;
    /// The orange (sphere r 0.036).
    pub const ORANGE: u16 = 21;
    /// The can (cylinder r 0.033, h 0.122).
    pub const CAN: u16 = 22;
    /// The mouse (box 0.115 x 0.06 x 0.038).
    pub const MOUSE: u16 = 23;
}

/// The peer camera: 0.6 m above the table centre, looking down, image up = world +y,
/// vertical field of view 58 degrees.
pub fn peer_camera(width: u32, height: u32) -> Camera {
    let k = Intrinsics::from_vertical_fov(width, height, 58f32.to_radians());
    Camera::new(k, Camera::optical_look_at(Vec3::new(0.0, 0.0, 0.6), Vec3::ZERO, Vec3::Y))
}

/// A capsule of `radius_m` whose axis runs `length_m` (between the cap centres) along +z,
/// centred at the origin.
pub fn capsule(radius_m: f32, length_m: f32, segments: u32, cap_rings: u32) -> TriMesh {
    let mut profile = Vec::new();
    let half = 0.5 * length_m;
    for i in 0..=cap_rings {
        let t = std::f32::consts::FRAC_PI_2 * i as f32 / cap_rings as f32;
        profile.push((radius_m * t.sin(), -half - radius_m * t.cos()));
    }
    for i in 0..=cap_rings {
        let t = std::f32::consts::FRAC_PI_2 * i as f32 / cap_rings as f32;
        profile.push((radius_m * t.cos(), half + radius_m * t.sin()));
    }
    TriMesh::lathe(&profile, segments)
}

/// The peer scene's items (see the module documentation), with or without the arm.
pub fn peer_scene(with_arm: bool) -> RenderScene {
    let mut scene = RenderScene::new(Lighting::default());
    let table = Material {
        texture: Texture::Grain { amount: 0.12, period_m: 0.012 },
        specular: 0.05,
        ..Material::plain([0.42, 0.27, 0.15])
    };
    let add = |scene: &mut RenderScene, mesh: TriMesh, pose: Pose3, material: Material, id: u16| {
        scene.items.push(RenderItem::new(Arc::new(RenderMesh::new(&mesh)), pose, material, id));
    };
    add(
        &mut scene,
        TriMesh::cuboid(Vec3::new(1.0, 0.8, 0.05)),
        Pose3::from_translation(Vec3::new(0.0, 0.0, -0.025)),
        table,
        ids::TABLE,
    );
    // The table shades nothing the camera sees (everything stands on it), and as a caster its
    // underside would fill the whole shadow map.
    scene.items[0].casts_shadow = false;
    let speckle = |rgb: [f32; 3], amount: f32| Material {
        texture: Texture::Speckle { amount, cell_m: 0.002 },
        specular: 0.25,
        shininess: 24.0,
        ..Material::plain(rgb)
    };
    add(
        &mut scene,
        TriMesh::sphere(0.037, 48, 24),
        Pose3::from_translation(Vec3::new(-0.20, -0.15, 0.037)),
        speckle([0.75, 0.08, 0.08], 0.12),
        ids::APPLE,
    );
    add(
        &mut scene,
        TriMesh::sphere(0.036, 48, 24),
        Pose3::from_translation(Vec3::new(0.15, -0.15, 0.036)),
        speckle([1.0, 0.55, 0.05], 0.15),
        ids::ORANGE,
    );
    let can = Material {
        texture: Texture::Band { colour: [0.8, 0.05, 0.05], z_min_m: -0.04, z_max_m: 0.04 },
        specular: 0.35,
        shininess: 48.0,
        ..Material::plain([0.6, 0.6, 0.62])
    };
    add(
        &mut scene,
        TriMesh::cylinder(0.033, 0.122, 48),
        Pose3::from_translation(Vec3::new(-0.15, 0.15, 0.061)),
        can,
        ids::CAN,
    );
    let mouse = Material { specular: 0.35, shininess: 32.0, ..Material::plain([0.1, 0.1, 0.1]) };
    add(
        &mut scene,
        TriMesh::cuboid(Vec3::new(0.115, 0.06, 0.038)),
        Pose3::from_parts(Vec3::new(0.20, 0.15, 0.019), Quat::from_rotation_z(30f32.to_radians())),
        mouse,
        ids::MOUSE,
    );
    if with_arm {
        add_stand_in_arm(&mut scene);
    }
    scene
}

/// Capsule links from (-0.65, 0, 0) over the table, a flange and a two-finger gripper.
fn add_stand_in_arm(scene: &mut RenderScene) {
    let orange = Material { specular: 0.3, shininess: 24.0, ..Material::plain([1.0, 0.3, 0.0]) };
    let grey = Material { specular: 0.2, ..Material::plain([0.1, 0.1, 0.1]) };
    let steel = Material { specular: 0.5, shininess: 40.0, ..Material::plain([0.55, 0.55, 0.58]) };
    let mut id = super::bench::ids::ARM_FIRST;
    let mut push = |scene: &mut RenderScene, mesh: TriMesh, pose: Pose3, material: Material| {
        scene.items.push(RenderItem::new(Arc::new(RenderMesh::new(&mesh)), pose, material, id));
        id += 1;
    };
    push(scene, TriMesh::cylinder(0.09, 0.15, 64), Pose3::from_translation(Vec3::new(-0.65, 0.0, 0.075)), grey);
    // Roughly the peers' iiwa at q*: up from the base, then stretched out over the table at
    // z of about 0.3-0.36 m, the wrist pointing down at x = 0.14.
    let links = [
        (Vec3::new(-0.65, 0.0, 0.15), Vec3::new(-0.65, 0.0, 0.34), 0.065),
        (Vec3::new(-0.65, 0.0, 0.34), Vec3::new(-0.32, 0.0, 0.36), 0.06),
        (Vec3::new(-0.32, 0.0, 0.36), Vec3::new(-0.02, 0.0, 0.36), 0.055),
        (Vec3::new(-0.02, 0.0, 0.36), Vec3::new(0.14, 0.0, 0.37), 0.05),
        (Vec3::new(0.14, 0.0, 0.37), Vec3::new(0.14, 0.0, 0.33), 0.045),
    ];
    for (a, b, r) in links {
        let axis = b - a;
        let pose = Pose3::from_parts(0.5 * (a + b), Quat::from_rotation_arc(Vec3::Z, axis.normalize()));
        push(scene, capsule(r, axis.length(), 64, 11), pose, orange);
    }
    push(scene, TriMesh::cylinder(0.035, 0.02, 48), Pose3::from_translation(Vec3::new(0.14, 0.0, 0.32)), steel);
    push(
        scene,
        TriMesh::cuboid(Vec3::new(0.093, 0.067, 0.06)),
        Pose3::from_translation(Vec3::new(0.14, 0.0, 0.28)),
        grey,
    );
    for side in [-1.0, 1.0] {
        let pose = Pose3::from_translation(Vec3::new(0.14 + side * 0.035, 0.0, 0.225));
        push(scene, TriMesh::cuboid(Vec3::new(0.012, 0.03, 0.05)), pose, steel);
    }
}

/// Median time of one RGB + depth + segmentation frame of the peer scene (shadows on).
pub fn bench_render(width: u32, height: u32, with_arm: bool, warmup: usize, runs: usize) -> BenchRow {
    let scene = peer_scene(with_arm);
    let camera = peer_camera(width, height);
    let mut renderer = Renderer::new();
    let mut frame = Frame::new(width, height);
    let ms = time_runs(warmup, runs, || renderer.render_into(&scene, &camera, &mut frame));
    let what = if with_arm { "render rgb+depth+seg, objects + arm" } else { "render rgb+depth+seg, objects" };
    BenchRow::from_samples(what, width, height, scene.triangle_count(), ms)
}

/// Median time of depth -> point cloud (valid pixels, with pixel indices) in the camera frame
/// (`world = false`) or the world frame, on the peer scene's depth image.
pub fn bench_backproject(width: u32, height: u32, world: bool, warmup: usize, runs: usize) -> BenchRow {
    let scene = peer_scene(false);
    let camera = peer_camera(width, height);
    let frame = Renderer::new().render(&scene, &camera);
    let rays = RayGrid::new(&camera.intrinsics);
    let mut cloud = PointCloud::new();
    let pose = if world { camera.world_from_camera } else { Pose3::IDENTITY };
    let ms = time_runs(warmup, runs, || rays.backproject_into(&frame.depth_m, &pose, &mut cloud));
    let what = if world { "depth -> cloud, world frame" } else { "depth -> cloud, camera frame" };
    BenchRow::from_samples(what, width, height, 0, ms)
}

/// Median time of the default sensor model on a 640x480 frame of the peer scene.
pub fn bench_noise(width: u32, height: u32, warmup: usize, runs: usize) -> BenchRow {
    let camera = peer_camera(width, height);
    let clean = Renderer::new().render(&peer_scene(true), &camera);
    let mut frame = clean.clone();
    let mut rng = crate::rng::trial_rng(0, 0, crate::rng::Stream::SensorNoise);
    let noise = NoiseConfig::default();
    let ms = time_runs(warmup, runs, || {
        frame.depth_m.copy_from_slice(&clean.depth_m);
        frame.rgb.copy_from_slice(&clean.rgb);
        apply_noise(&mut frame, &noise, &mut rng);
    });
    BenchRow::from_samples("sensor noise (depth, edges, rgb, exposure)", width, height, 0, ms)
}

/// Median time of the cloud a grasp detector starts from: world-frame back-projection, the
/// workspace crop above the table, 4 mm voxels and normals (radius 1 cm).
pub fn bench_cloud_pipeline(width: u32, height: u32, warmup: usize, runs: usize) -> BenchRow {
    let camera = peer_camera(width, height);
    let frame = Renderer::new().render(&peer_scene(true), &camera);
    let rays = RayGrid::new(&camera.intrinsics);
    let mut cloud = PointCloud::new();
    let workspace = Aabb { min: Vec3::new(-0.5, -0.4, -0.01), max: Vec3::new(0.5, 0.4, 0.3) };
    let ms = time_runs(warmup, runs, || {
        rays.backproject_into(&frame.depth_m, &camera.world_from_camera, &mut cloud);
        cloud.crop_box(&workspace);
        let mut down = voxel_downsample(&cloud, 0.004);
        estimate_normals(&mut down, &NormalOptions::default(), camera.position());
    });
    BenchRow::from_samples("cloud: world, crop, 4 mm voxels, normals", width, height, 0, ms)
}

/// The rows of `graspbench bench render`: 640x480 and 320x240 with and without the arm,
/// back-projection at 640x480, and (for the trial budget) the noise model and the cloud
/// pipeline; `runs` timed runs each after a few warm-up runs.
pub fn render_suite(runs: usize) -> Vec<BenchRow> {
    let warmup = 5;
    vec![
        bench_render(640, 480, false, warmup, runs),
        bench_render(640, 480, true, warmup, runs),
        bench_render(320, 240, false, warmup, runs),
        bench_render(320, 240, true, warmup, runs),
        bench_backproject(640, 480, false, warmup, runs),
        bench_backproject(640, 480, true, warmup, runs),
        bench_noise(640, 480, warmup, runs),
        bench_cloud_pipeline(640, 480, warmup, runs.min(21)),
    ]
}
