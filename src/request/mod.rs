//! The library-owned render request: [`Options`] in, a validated [`RenderRequest`] with the
//! scene's defaults, and [`RenderRequest::run`], the one entry point of a render. The
//! command line, `weld bench`, `weld compare`, `weld report` and the Python package are
//! clients of it; none of them resolves a default or checks a limit itself.
//!
//! What a request does, in order:
//! 1. [`RenderRequest::new`]: every option checked against the others and against the
//!    scene file's defaults (film, sampler, integrator), memory limits, path lengths,
//!    ranges and parts ([`plan`]), and the files it writes: none twice, none over an
//!    input, a state file that exists only continued or replaced on request ([`outputs`]).
//! 2. [`RenderRequest::load_scene`]: the scene built for the request's camera and filter.
//! 3. [`RenderRequest::run`]: the merging radius checked against the built scene (and the
//!    state file against the scene's files, [`Scene::inputs`]), a state
//!    resumed (its fingerprint, range and channels checked), output variables summed per
//!    iteration, checkpoints written ([`checkpoint`]), iterations rendered on the request's
//!    threads until the budget is spent or the [`Control`] asks to stop.

pub mod checkpoint;
pub mod options;
pub mod outputs;
pub mod parse;
pub mod plan;

use std::path::PathBuf;

use crate::aov::{self, Aov};
use crate::error::{Error, Result};
use crate::film::Accumulator;
use crate::filter::{Filter, ImageFilter};
use crate::render::{run_loop, Budget, Control, Progress, Rendered};
use crate::scene::mitsuba::FileOptions;
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::state::{Fingerprint, State};
use crate::transport::observer::{NoObserver, Observer};
use crate::transport::{vcm, Algorithm, Settings};

pub use checkpoint::Checkpointer;
pub use options::{Iterations, OptionName, Options, OPTION_NAMES};
pub use outputs::Output;
pub use plan::Plan;

use parse::{parse_budget_typed, parse_light_paths, parse_resolution_typed};

/// A validated render: what to render, how, for how long, and what it writes.
#[derive(Clone, Debug)]
pub struct RenderRequest {
    /// The scene to load ([`RenderRequest::load_scene`]); `None` for a request made for a
    /// scene the caller built ([`RenderRequest::of`]).
    pub scene: Option<SceneSpec>,
    /// How to load a scene file (`define`, `lenient`).
    pub file_options: FileOptions,
    pub algorithm: Algorithm,
    pub settings: Settings,
    /// When to stop (with a range, [`Plan::budget`] gives the loop's budget).
    pub budget: Budget,
    pub camera: CameraSettings,
    /// The reconstruction filter replacing the scene's.
    pub filter: Option<Filter>,
    /// The image file (the default state path derives from it).
    pub output: PathBuf,
    /// Threads of the render's own pool; `None` renders on the caller's rayon pool.
    pub threads: Option<usize>,
    /// Directory of per-technique images (written by the client, from the observer).
    pub technique_images: Option<PathBuf>,
    /// Per-technique images also unweighted.
    pub unweighted: bool,
    /// Iterations, checkpoints, resume.
    pub plan: Plan,
    /// Output variables summed beside the image (with `denoise`, albedo and normal).
    pub aovs: Vec<Aov>,
    /// A denoised image is asked for (the client denoises: the library has no denoiser).
    pub denoise: bool,
    /// Sums to continue, held in memory (a state file continues through [`Plan::resume`]):
    /// they hold the plan's first iterations, and the render goes on after them.
    pub accumulator: Option<Accumulator>,
}

/// What a client hears of and says to a running render.
pub struct Hooks<'a, O: Observer = NoObserver> {
    /// Stop requests from outside (signals, a KeyboardInterrupt).
    pub control: Control,
    /// Called after every finished iteration.
    pub progress: Option<&'a mut (dyn FnMut(&Progress) + Send)>,
    /// Sees every contribution of the VCM family's iterations (per-technique images).
    pub observer: &'a O,
}

impl Default for Hooks<'_, NoObserver> {
    fn default() -> Self {
        Hooks {
            control: Control::default(),
            progress: None,
            observer: &NoObserver,
        }
    }
}

impl RenderRequest {
    /// A request to render `budget` iterations or seconds of a scene the caller builds,
    /// from iteration 0, on the caller's rayon pool, without state files or output
    /// variables.
    pub fn of(algorithm: Algorithm, settings: Settings, budget: Budget) -> RenderRequest {
        RenderRequest {
            scene: None,
            file_options: FileOptions::default(),
            algorithm,
            settings,
            budget,
            camera: CameraSettings {
                width: 512,
                height: 512,
                projection: crate::camera::Projection::Perspective,
            },
            filter: None,
            output: PathBuf::new(),
            threads: None,
            technique_images: None,
            unweighted: false,
            plan: Plan::of(budget),
            aovs: Vec::new(),
            denoise: false,
            accumulator: None,
        }
    }

    /// The same request with its iterations starting at global index `first` (a range of
    /// a larger render: random streams and the radius schedule depend on the index only).
    pub fn starting_at(mut self, first: u64) -> RenderRequest {
        match &mut self.plan.range {
            Some(r) => *r = first..first + (r.end - r.start),
            None => self.plan.start = first,
        }
        self
    }

    /// The same request with another budget, from the same first iteration.
    pub fn with_budget(mut self, budget: Budget) -> RenderRequest {
        let first = self.plan.first();
        self.budget = budget;
        self.plan.range = match budget {
            Budget::Iterations(n) => Some(first..first + n),
            Budget::Time(_) => None,
        };
        self.plan.start = first;
        self
    }

    /// Validates `o` with the defaults of its scene into a request.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the option, or the scene file's error where its defaults
    /// are read.
    pub fn new(o: &Options) -> Result<RenderRequest> {
        let scene = SceneSpec::parse(o.scene.as_deref().unwrap_or("smallvcm-0"))?;
        let algorithm = o.algorithm.unwrap_or(Algorithm::Vcm);
        let file_options = FileOptions {
            defines: o.defines.clone(),
            lenient: o.lenient,
            quiet: false,
        };
        // A scene file supplies the defaults of the resolution, the iterations, the path
        // length and the camera.
        let file = scene.file_settings(&file_options)?;
        let default_iterations = file.map_or(1, |f| f.sample_count);
        let (range, count) = match &o.iterations {
            Some(Iterations::Range(r)) => (Some(r.clone()), None),
            Some(Iterations::Count(n)) => (None, Some(*n)),
            None => (None, None),
        };
        let budget = parse_budget_typed(count, o.time, default_iterations);
        let (width, height) = match (o.resolution, &file) {
            (Some(r), _) => r,
            (None, Some(f)) => parse_resolution_typed(f.width, f.height)?,
            (None, None) => (512, 512),
        };
        let projection = o
            .camera
            .or(file.map(|f| f.projection))
            .unwrap_or(crate::camera::Projection::Perspective);
        let settings = resolve_settings(o, &scene, file.as_ref(), width, height)?;
        if o.unweighted && o.technique_images.is_none() {
            return Err(Error::usage(
                "--unweighted: only valid together with --technique-images DIR",
            ));
        }
        if o.technique_images.is_some()
            && matches!(algorithm, Algorithm::EyeLight | Algorithm::PathTracing)
        {
            return Err(Error::usage(format!(
                "--technique-images: per-technique images need one of lt ppm bpm bpt vcm, not -a {}",
                algorithm.name()
            )));
        }
        let output = match &o.output {
            Some(p) => p.clone(),
            None => PathBuf::from(format!("{}_{}.png", scene.slug(), algorithm.name())),
        };
        let plan = plan::resolve_plan(o, range, budget, &output)?;
        let mut aovs = o.aov.clone().unwrap_or_default();
        if o.denoise {
            for a in [Aov::Albedo, Aov::Normal] {
                if !aovs.contains(&a) {
                    aovs.push(a);
                }
            }
        }
        let request = RenderRequest {
            scene: Some(scene),
            file_options,
            algorithm,
            settings,
            budget,
            camera: CameraSettings {
                width,
                height,
                projection,
            },
            filter: o.rfilter,
            output,
            threads: Some(o.threads.unwrap_or_else(parse::all_cores)),
            technique_images: o.technique_images.clone(),
            unweighted: o.unweighted,
            plan,
            aovs,
            denoise: o.denoise,
            accumulator: None,
        };
        request.check_outputs_early()?;
        Ok(request)
    }

    /// Builds the request's scene for its camera, with its filter.
    pub fn load_scene(&self) -> Result<Scene> {
        let spec = self
            .scene
            .as_ref()
            .ok_or_else(|| Error::usage("the request names no scene to load"))?;
        let mut scene = spec.build_with(self.camera, &self.file_options)?;
        if let Some(filter) = self.filter {
            scene.camera.filter = ImageFilter::new(filter)?;
        }
        Ok(scene)
    }

    /// Whether `scene` was built for this request's camera and filter (a client that keeps
    /// a built scene reuses it where this holds).
    pub fn fits(&self, camera: CameraSettings, filter: Option<Filter>) -> bool {
        self.camera == camera && self.filter == filter
    }

    /// The state's fingerprint of this request on `scene`: what a resume and a merge
    /// check. With the adaptive mix it holds the plan, so this runs the pilot.
    pub fn fingerprint(&self, scene: &Scene) -> Fingerprint {
        Fingerprint::of(scene, self.algorithm, &self.planned_settings(scene))
    }

    /// Whether this request's render needs the adaptive mix's plan (`vcm` with the
    /// adaptive mix, the plan not yet made).
    pub fn needs_mix_plan(&self) -> bool {
        self.algorithm == Algorithm::Vcm
            && self.settings.vcm_mix == crate::transport::VcmMix::Adaptive
            && self.settings.mix_plan.is_none()
    }

    /// The settings the render runs with: the request's, with the adaptive mix's plan
    /// where it needs one (the pilot runs here, on the current rayon pool).
    pub fn planned_settings(&self, scene: &Scene) -> Settings {
        let mut settings = self.settings.clone();
        if self.needs_mix_plan() {
            let plan = crate::transport::mix::pilot::plan(scene, &settings);
            settings.mix_plan = Some(std::sync::Arc::new(plan));
        }
        settings
    }

    /// Renders the request on `scene`: see the module's documentation. With a
    /// [`Plan::checkpoint`], the final state is written before this returns (also after an
    /// interruption).
    ///
    /// # Errors
    /// A merging radius too large for the scene, a state that is not this render's, a
    /// state file that cannot be written; never for a healthy request and scene.
    pub fn run<O: Observer>(&self, scene: &Scene, hooks: Hooks<'_, O>) -> Result<Rendered> {
        vcm::check_merging_radius(scene, self.algorithm, &self.settings)?;
        self.check_state_output(scene)?;
        match self.threads {
            None => self.run_here(scene, hooks),
            Some(n) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| Error::usage(format!("cannot start {n} threads: {e}")))?;
                pool.install(|| self.run_here(scene, hooks))
            }
        }
    }

    /// [`RenderRequest::run`] on the current rayon pool.
    fn run_here<O: Observer>(&self, scene: &Scene, hooks: Hooks<'_, O>) -> Result<Rendered> {
        let plan = &self.plan;
        // The adaptive mix's pilot, timed as part of the render (a time budget includes it).
        let pilot_start = std::time::Instant::now();
        let settings = self.planned_settings(scene);
        let pilot_seconds = pilot_start.elapsed().as_secs_f64();
        let needs_fingerprint = plan.checkpoint.is_some() || plan.resume.is_some();
        let fingerprint =
            needs_fingerprint.then(|| Fingerprint::of(scene, self.algorithm, &settings));
        let (start, resumed) = match (&plan.resume, fingerprint.as_ref()) {
            (Some(path), Some(f)) => {
                let (start, acc) = self.resume(path, f)?;
                (start, Some(acc))
            }
            _ => match &self.accumulator {
                Some(acc) => (plan.first() + acc.iterations(), Some(acc.clone())),
                None => (plan.first(), None),
            },
        };
        // A fresh render with output variables sums their channels from its first
        // iteration on.
        let resumed = resumed.or_else(|| {
            (!self.aovs.is_empty()).then(|| {
                let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
                let mut acc = Accumulator::new(w, h);
                aov::add_channels(&mut acc, &self.aovs);
                acc
            })
        });
        let mut checkpoints = match (&plan.checkpoint, fingerprint) {
            (Some(c), Some(f)) => Some(Checkpointer::new(c.clone(), plan.every, f, plan.first())),
            _ => None,
        };
        // The output variables of each finished iteration, before its checkpoint, so that
        // every channel of the sums holds the same iterations.
        let mut sums = |acc: &mut Accumulator, next: u64| {
            if !self.aovs.is_empty() {
                aov::accumulate(scene, settings.seed, next - 1..next, &self.aovs, acc);
            }
            if let Some(c) = &mut checkpoints {
                c.after_iteration(acc, next);
            }
        };
        let mut ignore = |_: &Progress| {};
        let Hooks {
            control,
            progress,
            observer,
        } = hooks;
        let budget = match plan.budget(self.budget) {
            Budget::Time(t) => Budget::Time((t - pilot_seconds).max(0.0)),
            b => b,
        };
        let mut rendered = run_loop(
            scene,
            self.algorithm,
            &settings,
            crate::render::Job {
                budget,
                first_iteration: start,
                accumulator: resumed,
                control,
            },
            progress.unwrap_or(&mut ignore),
            observer,
            &mut sums,
        )?;
        rendered.seconds += pilot_seconds;
        if let Some(c) = checkpoints {
            c.finish(rendered.accumulator.clone(), rendered.next_iteration)?;
        }
        Ok(rendered)
    }

    /// The resume point and sums of the state in `path`, checked to be this render's: the
    /// same fingerprint, a range that this request's continues, the same channels.
    fn resume(
        &self,
        path: &std::path::Path,
        fingerprint: &Fingerprint,
    ) -> Result<(u64, Accumulator)> {
        let plan = &self.plan;
        let state = State::read(path)?;
        let name = path.display().to_string();
        let refuse = |e: String| Error::usage(format!("--resume {name}: {e}"));
        state
            .fingerprint
            .check(&name, fingerprint, "this render")
            .map_err(refuse)?;
        let start = state.resume_point(plan.first()).map_err(refuse)?;
        if let Some(r) = plan.range.as_ref().filter(|r| start > r.end) {
            return Err(refuse(format!(
                "it holds iterations {}..{start}, beyond the {}..{} asked for",
                r.start, r.start, r.end
            )));
        }
        let mut expected = Accumulator::new(0, 0);
        aov::add_channels(&mut expected, &self.aovs);
        let names = |a: &Accumulator| {
            a.channels()
                .iter()
                .map(|c| c.name.clone())
                .collect::<Vec<_>>()
        };
        if names(state.accumulator()) != names(&expected) {
            return Err(refuse(format!(
                "it holds the channels [{}], this render sums [{}] (give the same --aov)",
                names(state.accumulator()).join(", "),
                names(&expected).join(", ")
            )));
        }
        Ok((start, state.into_accumulator()))
    }
}

/// The transport settings of `o` on `scene` (`file`: what the scene file says: its path
/// lengths and roulette depth, which the options override), for an image of `width` x
/// `height` (the light sub-paths' memory is checked with the image's).
fn resolve_settings(
    o: &Options,
    scene: &SceneSpec,
    file: Option<&crate::scene::mitsuba::FileSettings>,
    width: u32,
    height: u32,
) -> Result<Settings> {
    use crate::transport::{RadiusMode, Roulette};
    let mut settings = Settings::defaults_for(scene.kind());
    if let Some(f) = file {
        settings.max_path_length = f.max_path_length;
        if let Some(n) = f.min_path_length {
            settings.min_path_length = n;
        }
    }
    if let Some(n) = o.max_path_length {
        settings.max_path_length = n;
    }
    if let Some(n) = o.min_path_length {
        settings.min_path_length = n;
    }
    if settings.min_path_length > settings.max_path_length {
        let min = match o.min_path_length {
            Some(_) => "--min-path-length",
            None => "the scene's hide_emitters (shortest path)",
        };
        return Err(Error::usage(format!(
            "{min} {} is longer than --max-path-length {}",
            settings.min_path_length, settings.max_path_length
        )));
    }
    if let Some(a) = o.radius_alpha {
        settings.radius_alpha = a;
    }
    if let Some(s) = o.seed {
        settings.seed = s;
    }
    if let Some(n) = o.light_paths {
        let pixels = u64::from(width) * u64::from(height);
        settings.light_paths = Some(parse_light_paths(n, pixels)?);
    }
    if let Some(b) = o.mis_power {
        settings.mis_power = b;
    }
    if let Some(k) = o.light_sampler {
        settings.light_sampler = k;
    }
    if let Some(e) = o.emission_sampler {
        settings.emission_sampler = e;
    }
    if let Some(r) = o.rr {
        settings.roulette = r;
    }
    // The file's `rr_depth` is where Mitsuba's roulette starts: the same for Weld's.
    if let (Roulette::Throughput { start }, Some(d)) =
        (&mut settings.roulette, file.and_then(|f| f.rr_depth))
    {
        *start = d;
    }
    if let Some(m) = o.radius_mode {
        settings.radius_mode = m;
    }
    if let Some(m) = o.vcm_mix {
        settings.vcm_mix = m;
    }
    if let Some(f) = o.radius_factor {
        // Relative to the pixel footprint where radii follow the camera, to the scene's
        // radius otherwise.
        match settings.radius_mode {
            RadiusMode::Camera => settings.radius_scale = f,
            RadiusMode::Scene | RadiusMode::Pixel => settings.radius_factor = f,
        }
    }
    if let Some(s) = o.radius_scale {
        if settings.radius_mode == RadiusMode::Scene {
            return Err(Error::usage(
                "--radius-scale: only valid with --radius-mode camera or pixel",
            ));
        }
        if settings.radius_mode == RadiusMode::Camera && o.radius_factor.is_some() {
            return Err(Error::usage(
                "--radius-scale and --radius-factor both set the camera radius mode's footprint multiple: give one",
            ));
        }
        settings.radius_scale = s;
    }
    if o.memory_efficient {
        let max = crate::transport::vcm::MAX_COMPACT_LENGTH;
        if o.light_paths.is_some() {
            return Err(Error::usage(
                "--memory-efficient traces one light sub-path per pixel: --light-paths cannot be given",
            ));
        }
        if settings.max_path_length > max + 1 {
            return Err(Error::usage(format!(
                "--memory-efficient stores light vertices of at most {max} segments: --max-path-length must be at most {}",
                max + 1
            )));
        }
        settings.memory_efficient = true;
    }
    Ok(settings)
}

#[cfg(test)]
mod tests;
