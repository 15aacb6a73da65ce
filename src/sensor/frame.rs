//! One rendered RGB-D frame: sRGB colour, metric z-depth and instance segmentation, row-major.

/// The images of one frame, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sRGB colour, 3 bytes a pixel (R, G, B).
    pub rgb: Vec<u8>,
    /// z-depth in metres (distance along the optical axis); 0 where nothing is seen or the
    /// sensor reports no depth.
    pub depth_m: Vec<f32>,
    /// Instance id of the surface seen at each pixel; 0 where nothing is seen. Noise never
    /// touches it: it is the ground truth of the clean render.
    pub seg: Vec<u16>,
}

impl Frame {
    /// A black frame with no depth.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self { width, height, rgb: vec![0; 3 * n], depth_m: vec![0.0; n], seg: vec![0; n] }
    }

    /// Resizes the buffers (contents unspecified afterwards when the size changes).
    pub fn resize(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        self.rgb.resize(3 * n, 0);
        self.depth_m.resize(n, 0.0);
        self.seg.resize(n, 0);
    }

    /// The number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Row-major index of pixel `(column, row)`.
    pub fn index(&self, column: u32, row: u32) -> usize {
        row as usize * self.width as usize + column as usize
    }

    /// The colour at a pixel.
    pub fn rgb_at(&self, column: u32, row: u32) -> [u8; 3] {
        let i = 3 * self.index(column, row);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The fraction of pixels with depth.
    pub fn valid_depth_fraction(&self) -> f32 {
        let valid = self.depth_m.iter().filter(|&&z| z > 0.0).count();
        valid as f32 / self.depth_m.len().max(1) as f32
    }
}
