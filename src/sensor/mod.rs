//! The eye-in-hand RGB-D camera: pinhole model, rendering, sensor noise and point clouds.
