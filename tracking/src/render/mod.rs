//! Renderer: spheres (world positions in metres, radii, velocities) → 8-bit camera frames,
//! with what the camera saw of each sphere (projected centre, visible fraction).
//!
//! Method (see docs/rendering.md):
//! - every pixel has one ray ([`crate::camera::Camera::pixel_ray`]); spheres are ray-cast
//!   only over the columns of each row their image can reach, so the cost is the beads'
//!   area, not pixels × beads; under parallel rays (orthographic, the default) a bead is a
//!   disc in pixel space and needs no rays at all; both paths shade a row at a time with
//!   branch-free `f32` kernels the compiler vectorises (AVX2 where the CPU has it);
//! - beads are composited front to back (sorted by depth along the view; exact for
//!   non-overlapping spheres under parallel rays): each pixel keeps the light gathered so far
//!   and the transmittance `T` left, a bead's coverage `α` (anti-aliased over a 1-px ramp of
//!   its silhouette) adds `T·α·shade` and leaves `T·(1 − α)`; the bead's visible area is
//!   `Σ T·α`; rows of a bead already hidden (T < 1/1024) are skipped where its area is
//!   known analytically (no refraction);
//! - motion blur: a bead moving more than `blur_step_px` during the exposure is sampled at
//!   evenly spaced times across the exposure (centred on the frame time), coverage and
//!   shade averaged per pixel;
//! - the static scene (tube interior, walls, glare, illumination) and sensor noise are
//!   applied per pixel at the end, then rounded to 8 bits;
//! - the picture is cut into bands of rows rendered in parallel (rayon); buffers live in the
//!   [`Renderer`] or per thread and are reused, nothing is allocated per pixel or per frame
//!   once warm.

mod kernel;
pub mod movie;
mod optics;
pub mod scene;
pub mod shading;
pub mod shadow;

use crate::camera::{Camera, Polarity, Projection};
use kernel::{
    composite_row, flat_row, ray_row, with_sharpness, BeadLook, FlatBead, RayBead, RayRow, LANES,
    MAX_SHARPNESS,
};
use ndarray::Array2;
use optics::{Optics, PixelRays};
use rayon::prelude::*;
use shading::{gaussian32, hash32, SceneMaps};
pub use shading::{Lighting, SceneStyle, Sensor};
pub use shadow::ShadowParams;
use shadow::{BeadLight, LampSamples};

/// One sphere to draw (world frame, SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Stable identifier (truth.csv's `particle`); also fixes the bead's reflectivity.
    pub id: u64,
    /// Centre (m) at the frame time.
    pub center: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Velocity (m/s), for motion blur over the exposure.
    pub velocity: [f64; 3],
}

/// What the camera saw of one sphere.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SphereView {
    /// Projected centre (px), NaN where the centre cannot be projected.
    pub x_px: f64,
    /// Projected centre (px), NaN where the centre cannot be projected.
    pub y_px: f64,
    /// The projected centre lies inside the picture.
    pub in_picture: bool,
    /// Fraction (0–1) of the bead's projected area seen in the picture: not hidden by nearer
    /// beads, not outside the picture and (with refraction) not outside the tube's clear
    /// aperture.
    pub visible_fraction: f64,
    /// Visible area (px², coverage-weighted).
    pub visible_area_px: f64,
}

/// Everything about the look of the frames besides the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Bead lighting.
    pub lighting: Lighting,
    /// Tube, walls and background.
    pub scene: SceneStyle,
    /// Sensor noise.
    pub sensor: Sensor,
    /// Blur beads over the camera's exposure.
    pub motion_blur: bool,
    /// Largest displacement (px) between two blur samples of a bead.
    pub blur_step_px: f64,
    /// Most blur samples per bead.
    pub max_blur_samples: u32,
    /// Beads shadow each other from the lamps (`None`, the default: every bead fully lit).
    pub shadows: Option<ShadowParams>,
}

impl RenderSettings {
    /// The experiment's look for a bead polarity: front-lit bright beads on a dark tube, or
    /// backlit dark beads on a light one; noise and motion blur on.
    pub fn for_polarity(p: Polarity) -> Self {
        RenderSettings {
            lighting: Lighting::for_polarity(p),
            scene: SceneStyle::for_polarity(p),
            sensor: Sensor::default(),
            motion_blur: true,
            blur_step_px: 1.0,
            max_blur_samples: 32,
            shadows: None,
        }
    }

    /// The look that goes with a camera (its `polarity`).
    pub fn for_camera(cam: &Camera) -> Self {
        Self::for_polarity(cam.polarity)
    }
}

/// A sphere made ready for one frame.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    index: u32,
    /// Centre at the first blur sample.
    first: [f64; 3],
    /// Centre displacement from one blur sample to the next.
    step: [f64; 3],
    samples: u32,
    r2: f64,
    inv_r: f64,
    /// Coverage α = 0.5 + (r² − ρ²)·ramp: a 1-px ramp across the silhouette.
    ramp: f64,
    /// Blinn half-vector of the key light and the view.
    half: [f64; 3],
    albedo: f64,
    /// Shares of the key and ambient light that reach the bead past the others.
    light: BeadLight,
    col0: usize,
    col1: usize,
    row0: usize,
    row1: usize,
    /// The bounding box was cut by the picture's edges.
    clipped: bool,
    /// Analytic projected area (px²).
    area_px: f64,
    depth: f64,
    /// Pixel-space disc for the orthographic path: first blur sample's centre (px), step
    /// between samples (px), radius (px).
    u_first: f64,
    v_first: f64,
    u_step: f64,
    v_step: f64,
    r_px: f64,
    /// Half extents (px) of the bead's image around one blur sample's centre, margins
    /// included (general path).
    half_u: f64,
    half_v: f64,
}

impl Prepared {
    /// The columns of row `y` the bead's image can reach: the blur samples' centres swept
    /// by an axis-aligned ellipse of semi-axes (`half_u`, `half_v`) px, inside the box.
    #[inline(always)]
    fn span(&self, y: f64, half_u: f64, half_v: f64) -> Option<(usize, usize)> {
        let last = f64::from(self.samples - 1);
        let (u_a, u_b) = (self.u_first, self.u_first + last * self.u_step);
        let (v_a, v_b) = (self.v_first, self.v_first + last * self.v_step);
        let gap = (v_a.min(v_b) - y).max(y - v_a.max(v_b)).max(0.0);
        if gap >= half_v {
            return None;
        }
        let half = half_u * (1.0 - (gap / half_v).powi(2)).sqrt();
        let c_lo = (u_a.min(u_b) - half).ceil().max(self.col0 as f64) as usize;
        let c_hi = (u_a.max(u_b) + half).floor().min(self.col1 as f64) as usize;
        (c_lo <= c_hi).then_some((c_lo, c_hi))
    }
}

/// Coverage of one sphere within one band.
#[derive(Debug, Clone, Copy)]
struct Coverage {
    sphere: u32,
    total: f64,
    visible: f64,
    missing: bool,
}

thread_local! {
    /// Per-thread light and transmittance of the band being rendered.
    static BAND_LIGHT: std::cell::RefCell<(Vec<f32>, Vec<f32>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Rows per parallel band.
const BAND_ROWS: usize = 8;
/// Below this transmittance a bead is hidden: its shade is skipped, and whole rows of it
/// where the visible fraction is taken against the analytic area (no refraction).
const HIDDEN_T: f32 = 1.0 / 1024.0;

/// Renders frames for one camera. Build once, render many frames.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    settings: RenderSettings,
    optics: Optics,
    maps: SceneMaps,
    key: [f64; 3],
    flat: FlatLight,
    /// Sample directions toward the lamps, when beads shadow each other.
    lamps: Option<LampSamples>,
    /// Light reaching each input sphere this frame.
    lights: Vec<BeadLight>,
    prepared: Vec<Prepared>,
    bands: Vec<Vec<u32>>,
    scratch: Vec<BandScratch>,
    /// Coverage summed over the bands, per prepared sphere.
    sums: Vec<Coverage>,
}

/// Per-band working memory, reused from frame to frame.
#[derive(Debug, Clone, Default)]
struct BandScratch {
    coverage: Vec<Coverage>,
    /// Per-column sums of coverage and premultiplied shade over a bead's blur samples
    /// (lengths in whole groups of [`LANES`] columns).
    alpha: Vec<f32>,
    lit: Vec<f32>,
    /// The rays of the row being drawn (general path).
    rays: RayRow,
}

impl Renderer {
    /// A renderer for a (validated) camera.
    pub fn new(camera: &Camera, settings: RenderSettings) -> Result<Self, String> {
        camera.validate()?;
        if !(settings.blur_step_px.is_finite() && settings.blur_step_px > 0.0) {
            return Err(format!(
                "blur_step_px must be a positive number of pixels, got {}",
                settings.blur_step_px
            ));
        }
        let n_bands = (camera.height_px as usize).div_ceil(BAND_ROWS);
        let key = settings.lighting.key_unit();
        Ok(Renderer {
            optics: Optics::new(camera),
            maps: SceneMaps::new(camera, &settings.scene),
            flat: FlatLight::new(camera, key),
            lamps: settings.shadows.map(|p| LampSamples::new(key, &p)),
            lights: Vec::new(),
            key,
            camera: camera.clone(),
            settings,
            prepared: Vec::new(),
            bands: vec![Vec::new(); n_bands],
            scratch: vec![BandScratch::default(); n_bands],
            sums: Vec::new(),
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The look.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// A new frame buffer of the camera's size (rows × columns).
    pub fn blank_frame(&self) -> Array2<u8> {
        Array2::zeros((
            self.camera.height_px as usize,
            self.camera.width_px as usize,
        ))
    }

    /// Renders one frame into `image` (resized to height × width if needed) and fills `views`
    /// with one entry per input sphere, in input order. `frame` numbers the noise.
    pub fn render(
        &mut self,
        spheres: &[Sphere],
        frame: u64,
        image: &mut Array2<u8>,
        views: &mut Vec<SphereView>,
    ) {
        let (w, h) = (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        );
        if image.dim() != (h, w) || !image.is_standard_layout() {
            *image = self.blank_frame();
        }
        views.clear();
        views.extend(spheres.iter().map(|_| SphereView::default()));
        self.prepare(spheres, views);
        let Some(pixels) = image.as_slice_mut() else {
            return;
        };
        let ctx = BandContext {
            lighting: &self.settings.lighting,
            sensor: &self.settings.sensor,
            noise_key: self.settings.sensor.frame_key(frame),
            maps: &self.maps,
            spheres: &self.prepared,
            key: self.key,
            flat: &self.flat,
            width: w,
        };
        let band_len = BAND_ROWS * w;
        let optics = &self.optics;
        pixels
            .par_chunks_mut(band_len)
            .zip(self.bands.par_iter())
            .zip(self.scratch.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((px, list), scratch))| {
                // The band's light and transmittance, in a per-thread buffer that stays in
                // cache from one band to the next.
                BAND_LIGHT.with_borrow_mut(|(l, t)| {
                    l.clear();
                    l.resize(px.len(), 0.0);
                    t.clear();
                    t.resize(px.len(), 1.0);
                    let band = Band {
                        row0: b * BAND_ROWS,
                        pixels: px,
                        light: l,
                        through: t,
                    };
                    match optics {
                        Optics::Orthographic => ctx.band(&FlatPainter, band, list, scratch),
                        Optics::Pinhole(o) => {
                            ctx.band(&RayPainter::new(o, ctx.key), band, list, scratch)
                        }
                        Optics::Table(o) => {
                            ctx.band(&RayPainter::new(o, ctx.key), band, list, scratch)
                        }
                    }
                })
            });
        self.finish_views(views);
    }

    /// Projects, bounds, sorts and bins the spheres.
    fn prepare(&mut self, spheres: &[Sphere], views: &mut [SphereView]) {
        let cam = &self.camera;
        let (w, h) = (cam.width_px as usize, cam.height_px as usize);
        let exposure = if self.settings.motion_blur {
            cam.exposure_s
        } else {
            0.0
        };
        let refracting = cam.refraction.is_some();
        let (widen, pad) = match (refracting, cam.projection) {
            (true, _) => (1.3, 2.0),
            (false, Projection::Perspective) => (1.1, 1.5),
            (false, Projection::Orthographic) => (1.0, 1.5),
        };
        let eye = cam.pinhole_m();
        match &self.lamps {
            Some(l) => l.light(spheres, 0.5e-3 * cam.tube_diameter_mm, &mut self.lights),
            None => {
                self.lights.clear();
                self.lights.resize(spheres.len(), BeadLight::OPEN);
            }
        }
        self.prepared.clear();
        for (i, (s, view)) in spheres.iter().zip(views.iter_mut()).enumerate() {
            let c = s.center;
            let Some(((u, v), j)) = cam.project_with_jacobian(c) else {
                view.x_px = f64::NAN;
                view.y_px = f64::NAN;
                continue;
            };
            view.x_px = u;
            view.y_px = v;
            view.in_picture =
                (-0.5..w as f64 - 0.5).contains(&u) && (-0.5..h as f64 - 0.5).contains(&v);
            let r = s.radius;
            if !(r > 0.0 && r.is_finite() && c.iter().all(|x| x.is_finite())) {
                continue;
            }
            let det = (j[0][0] * j[1][1] - j[0][1] * j[1][0]).abs();
            let k = det.sqrt();
            // Image displacement over the exposure and the number of blur samples.
            let vel = if s.velocity.iter().all(|x| x.is_finite()) {
                s.velocity
            } else {
                [0.0; 3]
            };
            let du = (j[0][0] * vel[0] + j[0][1] * vel[2]) * exposure;
            let dv = (j[1][0] * vel[0] + j[1][1] * vel[2]) * exposure;
            let travel = du.hypot(dv) + (vel[1] * exposure).abs() * k;
            let samples = ((travel / self.settings.blur_step_px).ceil() as u32)
                .clamp(1, self.settings.max_blur_samples.max(1));
            let half_u = widen * r * j[0][0].hypot(j[0][1]) + pad;
            let half_v = widen * r * j[1][0].hypot(j[1][1]) + pad;
            let (u_lo, u_hi) = (u - 0.5 * du.abs() - half_u, u + 0.5 * du.abs() + half_u);
            let (v_lo, v_hi) = (v - 0.5 * dv.abs() - half_v, v + 0.5 * dv.abs() + half_v);
            if u_hi < 0.0 || v_hi < 0.0 || u_lo > (w - 1) as f64 || v_lo > (h - 1) as f64 {
                continue;
            }
            let clipped =
                u_lo < 0.0 || v_lo < 0.0 || u_hi > (w - 1) as f64 || v_hi > (h - 1) as f64;
            let clamp_px = |x: f64, n: usize| x.clamp(0.0, (n - 1) as f64) as usize;
            let (t0, dt) = if samples > 1 {
                (
                    -0.5 * exposure * (1.0 - 1.0 / f64::from(samples)),
                    exposure / f64::from(samples),
                )
            } else {
                (0.0, 0.0)
            };
            let view_dir = match (refracting, cam.projection) {
                (false, Projection::Perspective) => {
                    let e = [eye[0] - c[0], eye[1] - c[1], eye[2] - c[2]];
                    let n = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
                    [e[0] / n, e[1] / n, e[2] / n]
                }
                _ => [0.0, -1.0, 0.0],
            };
            let hv = [
                self.key[0] + view_dir[0],
                self.key[1] + view_dir[1],
                self.key[2] + view_dir[2],
            ];
            let hn = (hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2])
                .sqrt()
                .max(1e-12);
            let depth = match (refracting, cam.projection) {
                (false, Projection::Perspective) => {
                    let e = [c[0] - eye[0], c[1] - eye[1], c[2] - eye[2]];
                    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
                }
                _ => c[1],
            };
            self.prepared.push(Prepared {
                index: i as u32,
                first: [c[0] + vel[0] * t0, c[1] + vel[1] * t0, c[2] + vel[2] * t0],
                step: [vel[0] * dt, vel[1] * dt, vel[2] * dt],
                samples,
                r2: r * r,
                inv_r: 1.0 / r,
                ramp: k / (2.0 * r),
                half: [hv[0] / hn, hv[1] / hn, hv[2] / hn],
                albedo: self.settings.lighting.albedo(s.id),
                light: self.lights[i],
                col0: clamp_px(u_lo.floor(), w),
                col1: clamp_px(u_hi.ceil(), w),
                row0: clamp_px(v_lo.floor(), h),
                row1: clamp_px(v_hi.ceil(), h),
                clipped,
                area_px: match (refracting, cam.projection) {
                    (false, Projection::Perspective) => pinhole_area_px(cam, eye, c, r),
                    _ => std::f64::consts::PI * r * r * det,
                },
                depth,
                u_first: u + du * t0 / exposure.max(f64::MIN_POSITIVE),
                v_first: v + dv * t0 / exposure.max(f64::MIN_POSITIVE),
                u_step: du / f64::from(samples),
                v_step: dv / f64::from(samples),
                r_px: r * k,
                half_u,
                half_v,
            });
        }
        self.prepared
            .sort_unstable_by(|a, b| a.depth.total_cmp(&b.depth).then(a.index.cmp(&b.index)));
        for band in &mut self.bands {
            band.clear();
        }
        for (pi, p) in self.prepared.iter().enumerate() {
            for b in p.row0 / BAND_ROWS..=p.row1 / BAND_ROWS {
                self.bands[b].push(pi as u32);
            }
        }
    }

    /// Turns the per-band coverage into visible fractions.
    fn finish_views(&mut self, views: &mut [SphereView]) {
        let sums = &mut self.sums;
        sums.clear();
        sums.resize(self.prepared.len(), Coverage::new(0));
        for band in &self.scratch {
            for c in &band.coverage {
                let s = &mut sums[c.sphere as usize];
                s.total += c.total;
                s.visible += c.visible;
                s.missing |= c.missing;
            }
        }
        for (p, c) in self.prepared.iter().zip(sums.iter()) {
            let (total, visible, missing) = (c.total, c.visible, c.missing);
            // Without refraction the coverage integrates to the analytic area (and rows
            // hidden behind nearer beads are skipped).
            let whole = if p.clipped || missing || self.optics.analytic_area() {
                p.area_px
            } else {
                total
            };
            let view = &mut views[p.index as usize];
            view.visible_area_px = visible;
            view.visible_fraction = if whole > 0.0 {
                (visible / whole).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
    }
}

/// Lighting in the picture's pixel axes, for the orthographic path: with the pixel offset
/// (Δc, Δr) from a bead's centre and the surface height h (px, toward the camera), the unit
/// normal is (Δc·ĉ + Δr·r̂ − h·ŷ)/R, so n·L = (Δc·cL + Δr·rL − h·yL)/R.
#[derive(Debug, Clone, Copy)]
struct FlatLight {
    key: [f32; 3],
    half: [f32; 3],
}

impl FlatLight {
    fn new(cam: &Camera, key: [f64; 3]) -> Self {
        let o = cam.midplane_point(0.0, 0.0);
        let unit = |p: [f64; 3]| {
            let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            [d[0] / n, d[1] / n, d[2] / n]
        };
        let (c, r) = (
            unit(cam.midplane_point(1.0, 0.0)),
            unit(cam.midplane_point(0.0, 1.0)),
        );
        let h = [key[0], key[1] - 1.0, key[2]];
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt().max(1e-12);
        let h = [h[0] / hn, h[1] / hn, h[2] / hn];
        let along = |v: [f64; 3]| {
            [
                (v[0] * c[0] + v[1] * c[1] + v[2] * c[2]) as f32,
                (v[0] * r[0] + v[1] * r[1] + v[2] * r[2]) as f32,
                v[1] as f32,
            ]
        };
        FlatLight {
            key: along(key),
            half: along(h),
        }
    }
}

/// Exact area (px²) of the image of a sphere of radius `r` at `c` (m) through the pinhole
/// `eye` on the mid-plane: an ellipse of semi-axes f·sin α·cos α/(cos²θ − sin²α) and
/// f·sin α/√(cos²θ − sin²α), with sin α = r/L (L the distance to the eye), θ the angle off
/// the optical axis and f the pinhole's distance to the mid-plane in pixels.
fn pinhole_area_px(cam: &Camera, eye: [f64; 3], c: [f64; 3], r: f64) -> f64 {
    let e = [c[0] - eye[0], c[1] - eye[1], c[2] - eye[2]];
    let l = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    let (sin_a, cos_t) = (r / l, e[1] / l);
    let q = cos_t * cos_t - sin_a * sin_a;
    if q <= 0.0 {
        return 0.0;
    }
    let f = cam.camera_distance_mm * cam.px_per_mm;
    let cos_a = (1.0 - sin_a * sin_a).sqrt();
    std::f64::consts::PI * (f * sin_a * cos_a / q) * (f * sin_a / q.sqrt())
}

/// Read-only state shared by the bands of one frame.
struct BandContext<'a> {
    lighting: &'a Lighting,
    sensor: &'a Sensor,
    noise_key: u64,
    maps: &'a SceneMaps,
    spheres: &'a [Prepared],
    key: [f64; 3],
    flat: &'a FlatLight,
    width: usize,
}

/// How one projection path draws a bead: its kernel constants, how far its image reaches,
/// the row's rays, and one blur sample on a run of a row's columns.
trait BeadPainter: Sync {
    type Bead;
    /// Rows of a bead hidden behind nearer ones may be skipped (its area is analytic).
    fn skip_hidden(&self) -> bool;
    fn bead(&self, ctx: &BandContext<'_>, s: &Prepared) -> Self::Bead;
    /// Half extents (px) of the bead's image round one blur sample's centre.
    fn reach(&self, s: &Prepared) -> (f64, f64);
    /// Readies `lanes` columns of `row` from `c_lo`; true if a pixel there sees no bead.
    fn start_row(&self, row: usize, c_lo: usize, lanes: usize, rays: &mut RayRow) -> bool;
    /// Adds blur sample `k` of bead `s` to the row run from `c_lo`.
    #[allow(clippy::too_many_arguments)]
    fn sample<const SHARP: u32>(
        &self,
        bead: &Self::Bead,
        s: &Prepared,
        k: f64,
        row: usize,
        c_lo: usize,
        rays: &RayRow,
        a_acc: &mut [f32],
        l_acc: &mut [f32],
    );
}

/// Parallel rays: each bead is a disc in pixel space.
struct FlatPainter;

impl BeadPainter for FlatPainter {
    type Bead = FlatBead;
    fn skip_hidden(&self) -> bool {
        true
    }
    fn bead(&self, ctx: &BandContext<'_>, s: &Prepared) -> FlatBead {
        let r = s.r_px as f32;
        FlatBead {
            r2: r * r,
            inv_r: 1.0 / r,
            inv_2r: 0.5 / r,
            key: ctx.flat.key,
            half: ctx.flat.half,
            look: BeadLook::new(ctx.lighting, s.albedo, s.light),
        }
    }
    fn reach(&self, s: &Prepared) -> (f64, f64) {
        // Coverage > 0 where ρ² < R² + R.
        let reach = (s.r_px * s.r_px + s.r_px).sqrt();
        (reach, reach)
    }
    fn start_row(&self, _: usize, _: usize, _: usize, _: &mut RayRow) -> bool {
        false
    }
    #[inline(always)]
    fn sample<const SHARP: u32>(
        &self,
        bead: &FlatBead,
        s: &Prepared,
        k: f64,
        row: usize,
        c_lo: usize,
        _: &RayRow,
        a_acc: &mut [f32],
        l_acc: &mut [f32],
    ) {
        let x0 = (c_lo as f64 - s.u_first - k * s.u_step) as f32;
        let dy = (row as f64 - s.v_first - k * s.v_step) as f32;
        flat_row::<SHARP>(bead, x0, dy, a_acc, l_acc);
    }
}

/// One ray per pixel (perspective, refraction), cast at the beads whose image can reach it.
struct RayPainter<'r, R: PixelRays> {
    rays: &'r R,
    /// The point the rays' origins are measured from (m), `rays.reference()`.
    reference: [f64; 3],
    /// The unit key-light direction, as the kernels take it.
    key: [f32; 3],
}

impl<'r, R: PixelRays> RayPainter<'r, R> {
    fn new(rays: &'r R, key: [f64; 3]) -> Self {
        RayPainter {
            rays,
            reference: rays.reference(),
            key: key.map(|k| k as f32),
        }
    }
}

impl<R: PixelRays> BeadPainter for RayPainter<'_, R> {
    type Bead = RayBead;
    fn skip_hidden(&self) -> bool {
        // The visible fraction needs the summed coverage where the area is not analytic.
        self.rays.analytic_area()
    }
    fn bead(&self, ctx: &BandContext<'_>, s: &Prepared) -> RayBead {
        RayBead {
            r2: s.r2 as f32,
            inv_r: s.inv_r as f32,
            ramp: s.ramp as f32,
            key: self.key,
            half: s.half.map(|h| h as f32),
            look: BeadLook::new(ctx.lighting, s.albedo, s.light),
        }
    }
    fn reach(&self, s: &Prepared) -> (f64, f64) {
        (s.half_u, s.half_v)
    }
    fn start_row(&self, row: usize, c_lo: usize, lanes: usize, rays: &mut RayRow) -> bool {
        self.rays.fill_row(row, c_lo, lanes, rays)
    }
    #[inline(always)]
    fn sample<const SHARP: u32>(
        &self,
        bead: &RayBead,
        s: &Prepared,
        k: f64,
        _: usize,
        _: usize,
        rays: &RayRow,
        a_acc: &mut [f32],
        l_acc: &mut [f32],
    ) {
        let c = [0, 1, 2].map(|i| (s.first[i] + k * s.step[i] - self.reference[i]) as f32);
        ray_row::<SHARP>(bead, c, rays, a_acc, l_acc);
    }
}

/// The picture rows a worker renders, from `row0` on: 8-bit pixels, and the light gathered
/// and transmittance left per pixel.
struct Band<'a> {
    row0: usize,
    pixels: &'a mut [u8],
    light: &'a mut [f32],
    through: &'a mut [f32],
}

impl BandContext<'_> {
    /// Renders a band of rows: each bead of `list`, front to back, row
    /// by row over the columns its (blurred) image can cover, with the branch-free row
    /// kernels of `painter`'s path, which the compiler vectorises (AVX2 where the CPU has it).
    fn band<P: BeadPainter>(
        &self,
        painter: &P,
        band: Band<'_>,
        list: &[u32],
        scratch: &mut BandScratch,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.band_avx2(painter, band, list, scratch) };
        }
        self.band_body(painter, band, list, scratch)
    }

    /// [`BandContext::band`] compiled for AVX2 (the same IEEE arithmetic, wider lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn band_avx2<P: BeadPainter>(
        &self,
        painter: &P,
        band: Band<'_>,
        list: &[u32],
        scratch: &mut BandScratch,
    ) {
        self.band_body(painter, band, list, scratch)
    }

    #[inline(always)]
    fn band_body<P: BeadPainter>(
        &self,
        painter: &P,
        band: Band<'_>,
        list: &[u32],
        scratch: &mut BandScratch,
    ) {
        let Band {
            row0,
            pixels,
            light,
            through,
        } = band;
        let w = self.width;
        let rows = pixels.len() / w;
        let padded = w.div_ceil(LANES) * LANES;
        let BandScratch {
            coverage,
            alpha,
            lit,
            rays,
        } = scratch;
        coverage.clear();
        alpha.resize(padded, 0.0);
        lit.resize(padded, 0.0);
        rays.resize(padded);
        let sharp = self.lighting.sharpness.min(MAX_SHARPNESS);
        let skip_hidden = painter.skip_hidden();
        for &si in list {
            let s = &self.spheres[si as usize];
            let mut cov = Coverage::new(si);
            let bead = painter.bead(self, s);
            let (reach_u, reach_v) = painter.reach(s);
            let inv_samples = 1.0 / s.samples as f32;
            for row in s.row0.max(row0)..=s.row1.min(row0 + rows - 1) {
                let Some((c_lo, c_hi)) = s.span(row as f64, reach_u, reach_v) else {
                    continue;
                };
                let n = c_hi - c_lo + 1;
                let base = (row - row0) * w + c_lo;
                // Behind nearer beads already: nothing to add to the picture or the view.
                if skip_hidden && through[base..base + n].iter().all(|&t| t <= HIDDEN_T) {
                    continue;
                }
                let lanes = n.div_ceil(LANES) * LANES;
                cov.missing |= painter.start_row(row, c_lo, lanes, rays);
                let (a_acc, l_acc) = (&mut alpha[..lanes], &mut lit[..lanes]);
                a_acc.fill(0.0);
                l_acc.fill(0.0);
                for k in 0..s.samples {
                    let k = f64::from(k);
                    with_sharpness!(
                        sharp,
                        painter.sample(&bead, s, k, row, c_lo, rays, a_acc, l_acc)
                    );
                }
                let (total, visible) = composite_row(
                    &mut a_acc[..n],
                    &mut l_acc[..n],
                    inv_samples,
                    &mut light[base..base + n],
                    &mut through[base..base + n],
                );
                cov.total += f64::from(total);
                cov.visible += f64::from(visible);
            }
            coverage.push(cov);
        }
        self.develop(row0, pixels, light, through);
    }

    /// Static scene, noise and 8-bit rounding for the band's pixels.
    #[inline(always)]
    fn develop(&self, row0: usize, pixels: &mut [u8], light: &[f32], through: &[f32]) {
        let w = self.width;
        for (r, ((px, l), t)) in pixels
            .chunks_mut(w)
            .zip(light.chunks(w))
            .zip(through.chunks(w))
            .enumerate()
        {
            if self.maps.horizontal {
                self.develop_row::<true>(row0 + r, px, l, t);
            } else {
                self.develop_row::<false>(row0 + r, px, l, t);
            }
        }
    }

    /// One row of [`BandContext::develop`]; `H`: the tube runs along the rows, so the
    /// illumination varies along the row and the across-tube profiles are constant on it.
    #[inline(always)]
    fn develop_row<const H: bool>(
        &self,
        row: usize,
        pixels: &mut [u8],
        light: &[f32],
        through: &[f32],
    ) {
        let m = self.maps;
        let w = pixels.len();
        // A profile varies along this row (per-column values) or is constant on it.
        fn pick(varies: bool, v: &[f32], row: usize, w: usize) -> (f32, &[f32]) {
            if varies {
                (0.0, &v[..w])
            } else {
                (v[row], &[])
            }
        }
        let (il_c, il) = pick(H, &m.illum, row, w);
        let (g_c, g) = pick(!H, &m.gain, row, w);
        let (b_c, b) = pick(!H, &m.background, row, w);
        let (gl_c, gl) = pick(!H, &m.glare, row, w);
        let noisy = self.sensor.enabled;
        let read2 = (self.sensor.read_noise_dn * self.sensor.read_noise_dn) as f32;
        let shot = self.sensor.shot_noise as f32;
        let key = self.noise_key as u32 ^ (self.noise_key >> 32) as u32;
        let first = (row * w) as u32;
        for i in 0..w {
            let at = |c: f32, v: &[f32], varies: bool| if varies { v[i] } else { c };
            let il = at(il_c, il, H);
            let gain = at(g_c, g, !H);
            let bg = at(b_c, b, !H);
            let glare = at(gl_c, gl, !H);
            let mut v = il * (gain * light[i] + through[i] * bg + glare);
            if noisy {
                // Keyed by XOR: another frame's noise is an unrelated draw at every pixel.
                let h = hash32(key ^ first.wrapping_add(i as u32));
                v += (read2 + shot * v.max(0.0)).sqrt() * gaussian32(h);
            }
            // Through a clamped i32: conversions the compiler vectorises (saturating packs).
            pixels[i] = ((v + 0.5) as i32).clamp(0, 255) as u8;
        }
    }
}

impl Coverage {
    fn new(sphere: u32) -> Self {
        Coverage {
            sphere,
            total: 0.0,
            visible: 0.0,
            missing: false,
        }
    }
}
