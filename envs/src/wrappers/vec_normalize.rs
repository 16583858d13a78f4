//! `VecNormalize`: SB3's `VecNormalize` arithmetic over a batch of N envs
//! (documented on the type, which is exported).

use std::ops::Add;

use crate::error::EnvError;

/// SB3's `RunningMeanStd(epsilon=1e-4)`: the count its statistics start with.
const INITIAL_COUNT: f64 = 1e-4;

/// The settings of a [`VecNormalize`]; [`Default`] is SB3's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalizeSettings {
    /// Normalise observations (SB3's `norm_obs`, default `true`).
    pub obs: bool,
    /// Scale rewards by the running std of the discounted return (SB3's
    /// `norm_reward`, default `true`).
    pub reward: bool,
    /// The discount of the running return, in `[0, 1]` (default 0.99).
    pub gamma: f64,
    /// Normalised observations are clipped to `[-clip_obs, clip_obs]`
    /// (default 10).
    pub clip_obs: f64,
    /// Scaled rewards are clipped to `[-clip_reward, clip_reward]`
    /// (default 10).
    pub clip_reward: f64,
    /// Added to a variance before its square root (default `1e-8`; not the
    /// statistics' initial count, which is SB3's fixed `1e-4`).
    pub epsilon: f64,
}

impl Default for NormalizeSettings {
    fn default() -> NormalizeSettings {
        NormalizeSettings {
            obs: true,
            reward: true,
            gamma: 0.99,
            clip_obs: 10.0,
            clip_reward: 10.0,
            epsilon: 1e-8,
        }
    }
}

/// Everything a [`VecNormalize`] has learned, as plain data, so that a
/// checkpoint can store it and [`VecNormalize::set_state`] resume exactly.
/// The settings are not part of it: they come from the trainer's config.
#[derive(Debug, Clone, PartialEq)]
pub struct VecNormalizeState {
    /// The running mean of each observation component (`obs_dim` values).
    pub obs_mean: Vec<f64>,
    /// The running variance of each observation component (`obs_dim` values).
    pub obs_var: Vec<f64>,
    /// The number of observation rows seen, plus `1e-4`.
    pub obs_count: f64,
    /// The running mean of the discounted returns.
    pub ret_mean: f64,
    /// The running variance of the discounted returns.
    pub ret_var: f64,
    /// The number of returns seen, plus `1e-4`.
    pub ret_count: f64,
    /// Each env's discounted return so far in its episode (`num_envs` values).
    pub returns: Vec<f64>,
}

/// SB3's `RunningMeanStd` in float64.
#[derive(Debug, Clone, PartialEq)]
struct Moments {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
}

impl Moments {
    fn new(dim: usize) -> Moments {
        Moments {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: INITIAL_COUNT,
        }
    }

    /// `update_from_moments` with `batch_count` samples, component `j` of
    /// the batch having mean `batch(j).0` and `batch_var · batch_count` of
    /// `batch(j).1` (passed premultiplied because for float32 batches numpy
    /// rounds that product to float32).
    fn update(&mut self, batch_count: f64, batch: impl Fn(usize) -> (f64, f64)) {
        let count = self.count;
        let total = count + batch_count;
        for (j, (mean, var)) in self.mean.iter_mut().zip(&mut self.var).enumerate() {
            let (batch_mean, m_b) = batch(j);
            let delta = batch_mean - *mean;
            *mean += delta * batch_count / total;
            let m_a = *var * count;
            let m_2 = m_a + m_b + delta * delta * count * batch_count / (count + batch_count);
            *var = m_2 / (count + batch_count);
        }
        self.count = batch_count + count;
    }
}

/// A float type numpy sums pairwise.
trait PairwiseSum: Copy + Add<Output = Self> {
    const NEG_ZERO: Self;
}

impl PairwiseSum for f32 {
    const NEG_ZERO: f32 = -0.0;
}

impl PairwiseSum for f64 {
    const NEG_ZERO: f64 = -0.0;
}

/// numpy's `pairwise_sum` (`loops_utils.h.src`), which `np.sum` uses along
/// a contiguous axis: sequential below 8 values, eight interleaved partial
/// sums up to 128, halves (at a multiple of 8) above.
fn pairwise_sum<T: PairwiseSum>(a: &[T]) -> T {
    let n = a.len();
    if n < 8 {
        a.iter().fold(T::NEG_ZERO, |sum, &x| sum + x)
    } else if n <= 128 {
        let mut r = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]];
        let whole = n - n % 8;
        for block in a[8..whole].chunks_exact(8) {
            for (partial, &x) in r.iter_mut().zip(block) {
                *partial = *partial + x;
            }
        }
        let mut sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[whole..] {
            sum = sum + x;
        }
        sum
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_sum(&a[..half]) + pairwise_sum(&a[half..])
    }
}

/// Observation and reward normalisation for a batch of N envs with one set
/// of running statistics, as Stable-Baselines3's
/// `stable_baselines3.common.vec_env.VecNormalize`.
///
/// Unlike the single-env [`NormalizeObservation`](super::NormalizeObservation)
/// and [`NormalizeReward`](super::NormalizeReward), this owns no envs: it is
/// the arithmetic over the slices a trainer already has from its
/// [`VecEnv`](crate::VecEnv), so the trainer decides which observations
/// update the statistics. SB3's `step_wait` maps onto it as
///
/// ```text
/// drl                                         SB3
/// envs.step(actions)                          obs, rewards, dones = venv.step_wait()
/// norm.observations(&mut obs, training)       obs_rms.update(obs); normalize_obs(obs)
/// norm.rewards(r, dones, &mut out, training)  returns = returns·γ + r
///                                             ret_rms.update(returns)
///                                             clip(r / sqrt(ret_rms.var + ε))
///                                             returns[dones] = 0
/// norm.observation_frozen(&mut final_obs)     normalize_obs(terminal_observation)
/// ```
///
/// with `dones = terminated || truncated`; after a `VecEnv::reset`, call
/// [`VecNormalize::observations`] on the first observations and
/// [`VecNormalize::reset_returns`] (SB3's `reset`).
///
/// The statistics are SB3's `RunningMeanStd(epsilon=1e-4)`: float64 mean
/// and variance starting at 0 and 1 with count `1e-4`, merged with each
/// batch's moments by Chan et al.'s parallel update. Like numpy with SB3's
/// float32 observations, a batch's moments are computed in float32
/// (`np.mean`/`np.var` over axis 0: a row-by-row sum for `obs_dim > 1`,
/// numpy's pairwise sum for `obs_dim == 1`), and `batch_var · n` is rounded
/// to float32, so statistics match SB3's bit for bit. Rewards are taken as
/// the `f64`s a `VecEnv` gives; SB3's `DummyVecEnv` holds them in float32,
/// so pass `r as f32 as f64` to reproduce SB3 exactly for rewards that are
/// not float32 numbers.
///
/// ```
/// use drl_envs::wrappers::{NormalizeSettings, VecNormalize};
/// use drl_envs::{VecAction, VecEnv};
///
/// let mut envs = VecEnv::make("Pendulum-v1", 2).unwrap();
/// let mut norm = VecNormalize::new(3, 2, NormalizeSettings::default()).unwrap();
/// let mut obs = envs.reset(Some(0)).unwrap().to_vec();
/// norm.observations(&mut obs, true).unwrap();
/// norm.reset_returns();
/// let mut rewards = [0.0f64; 2];
/// for _ in 0..10 {
///     envs.step(VecAction::Continuous(&[0.5, -0.5])).unwrap();
///     let dones: Vec<bool> = (0..2)
///         .map(|i| envs.terminated()[i] || envs.truncated()[i])
///         .collect();
///     obs.copy_from_slice(envs.observations());
///     norm.observations(&mut obs, true).unwrap();
///     norm.rewards(envs.rewards(), &dones, &mut rewards, true).unwrap();
///     assert!(obs.iter().all(|o| o.abs() <= 10.0));
/// }
/// let saved = norm.state();
/// let mut resumed = VecNormalize::new(3, 2, NormalizeSettings::default()).unwrap();
/// resumed.set_state(&saved).unwrap();
/// assert_eq!(resumed.state(), saved);
/// ```
#[derive(Debug, Clone)]
pub struct VecNormalize {
    settings: NormalizeSettings,
    obs_dim: usize,
    num_envs: usize,
    obs_rms: Moments,
    ret_rms: Moments,
    returns: Vec<f64>,
    /// Float32 batch means, variances and (for `obs_dim == 1`) the squared
    /// deviations, kept to step without allocating.
    batch_mean: Vec<f32>,
    batch_var: Vec<f32>,
    deviations: Vec<f32>,
    return_deviations: Vec<f64>,
}

impl VecNormalize {
    /// Fresh statistics for `num_envs` envs observing `obs_dim` values each.
    /// Zero envs or components, `gamma` outside `[0, 1]`, a clip that is
    /// not positive or an epsilon that is negative or not finite is an
    /// [`EnvError::InvalidConfig`].
    pub fn new(
        obs_dim: usize,
        num_envs: usize,
        settings: NormalizeSettings,
    ) -> Result<VecNormalize, EnvError> {
        let invalid = |message: String| Err(EnvError::InvalidConfig(message));
        if obs_dim == 0 || num_envs == 0 {
            return invalid(format!(
                "VecNormalize needs at least one env and one observation component \
                 (got {num_envs} envs of {obs_dim} components)"
            ));
        }
        if !(0.0..=1.0).contains(&settings.gamma) {
            return invalid(format!(
                "VecNormalize gamma must be in [0, 1], got {}",
                settings.gamma
            ));
        }
        // Also refuses NaN clips, whose comparison is false.
        if !(settings.clip_obs > 0.0 && settings.clip_reward > 0.0) {
            return invalid(format!(
                "VecNormalize clips must be positive, got clip_obs {} and clip_reward {}",
                settings.clip_obs, settings.clip_reward
            ));
        }
        if !(settings.epsilon >= 0.0 && settings.epsilon.is_finite()) {
            return invalid(format!(
                "VecNormalize epsilon must be finite and not negative, got {}",
                settings.epsilon
            ));
        }
        Ok(VecNormalize {
            settings,
            obs_dim,
            num_envs,
            obs_rms: Moments::new(obs_dim),
            ret_rms: Moments::new(1),
            returns: vec![0.0; num_envs],
            batch_mean: vec![0.0; obs_dim],
            batch_var: vec![0.0; obs_dim],
            deviations: Vec::with_capacity(if obs_dim == 1 { num_envs } else { 0 }),
            return_deviations: Vec::with_capacity(num_envs),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NormalizeSettings {
        &self.settings
    }

    /// The length of one env's observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The number of envs, N.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The running mean of each observation component.
    pub fn obs_mean(&self) -> &[f64] {
        &self.obs_rms.mean
    }

    /// The running variance of each observation component.
    pub fn obs_var(&self) -> &[f64] {
        &self.obs_rms.var
    }

    /// The number of observation rows seen, plus `1e-4`.
    pub fn obs_count(&self) -> f64 {
        self.obs_rms.count
    }

    /// The running variance of the discounted return, which rewards are
    /// scaled by.
    pub fn ret_var(&self) -> f64 {
        self.ret_rms.var[0]
    }

    /// Each env's discounted return so far in its episode.
    pub fn returns(&self) -> &[f64] {
        &self.returns
    }

    /// Zeroes the running returns, as SB3's `reset` does; call it after
    /// resetting all envs.
    pub fn reset_returns(&mut self) {
        self.returns.fill(0.0);
    }

    /// Normalises the `[N, obs_dim]` batch of the envs' current observations
    /// in place, first adding it to the statistics when `update` (SB3 in
    /// training); with observation normalisation off it leaves the batch
    /// and the statistics alone.
    ///
    /// A batch of another length is an [`EnvError::WrongLength`]; a NaN or
    /// infinite value (checked only when normalising) is an
    /// [`EnvError::NonFinite`]; either way nothing changes.
    pub fn observations(&mut self, batch: &mut [f32], update: bool) -> Result<(), EnvError> {
        let expected = self.num_envs * self.obs_dim;
        if batch.len() != expected {
            return Err(EnvError::WrongLength {
                what: "observation batch",
                expected,
                got: batch.len(),
            });
        }
        if !self.settings.obs {
            return Ok(());
        }
        check_finite("observation batch", batch)?;
        if update {
            self.update_obs(batch);
        }
        self.normalize(batch);
        Ok(())
    }

    /// Normalises any number of observation rows in place with the current
    /// statistics, updating nothing: for evaluation and for the final
    /// observations of finished episodes. A length that is not a multiple
    /// of `obs_dim` is an [`EnvError::InvalidConfig`], a NaN or infinite
    /// value an [`EnvError::NonFinite`]; either way `obs` is left alone.
    pub fn observation_frozen(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        if !obs.len().is_multiple_of(self.obs_dim) {
            return Err(EnvError::InvalidConfig(format!(
                "observations to normalise have length {}, not a multiple of obs_dim {}",
                obs.len(),
                self.obs_dim
            )));
        }
        if !self.settings.obs {
            return Ok(());
        }
        check_finite("observations", obs)?;
        self.normalize(obs);
        Ok(())
    }

    /// Writes the envs' rewards of one step into `out`, scaled by the
    /// running std of the discounted return and clipped (unchanged with
    /// reward normalisation off); `dones[i]` is `terminated || truncated`
    /// of env `i`. With `update` (SB3 in training), each running return is
    /// first discounted and added to, and the returns added to the
    /// statistics; then the returns of the envs that are done restart at 0
    /// whatever `update` is, in SB3's order.
    ///
    /// `rewards`, `dones` or `out` not of length N is an
    /// [`EnvError::WrongLength`]; a NaN or infinite reward an
    /// [`EnvError::NonFinite`]; either way nothing changes.
    pub fn rewards(
        &mut self,
        rewards: &[f64],
        dones: &[bool],
        out: &mut [f64],
        update: bool,
    ) -> Result<(), EnvError> {
        let n = self.num_envs;
        for (what, len) in [
            ("rewards", rewards.len()),
            ("dones", dones.len()),
            ("normalised rewards", out.len()),
        ] {
            if len != n {
                return Err(EnvError::WrongLength {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        check_finite("rewards", rewards)?;
        if update {
            for (ret, &reward) in self.returns.iter_mut().zip(rewards) {
                *ret = *ret * self.settings.gamma + reward;
            }
            self.update_returns();
        }
        if self.settings.reward {
            let scale = (self.ret_rms.var[0] + self.settings.epsilon).sqrt();
            let clip = self.settings.clip_reward;
            for (o, &reward) in out.iter_mut().zip(rewards) {
                *o = (reward / scale).clamp(-clip, clip);
            }
        } else {
            out.copy_from_slice(rewards);
        }
        for (ret, &done) in self.returns.iter_mut().zip(dones) {
            if done {
                *ret = 0.0;
            }
        }
        Ok(())
    }

    /// A copy of the statistics and running returns.
    pub fn state(&self) -> VecNormalizeState {
        VecNormalizeState {
            obs_mean: self.obs_rms.mean.clone(),
            obs_var: self.obs_rms.var.clone(),
            obs_count: self.obs_rms.count,
            ret_mean: self.ret_rms.mean[0],
            ret_var: self.ret_rms.var[0],
            ret_count: self.ret_rms.count,
            returns: self.returns.clone(),
        }
    }

    /// Replaces the statistics and running returns by a saved
    /// [`state`](VecNormalize::state). Vectors of the wrong length are an
    /// [`EnvError::WrongLength`], a NaN or infinite value an
    /// [`EnvError::NonFinite`], a negative variance or a count that is not
    /// positive an [`EnvError::InvalidConfig`]; then nothing changes.
    pub fn set_state(&mut self, state: &VecNormalizeState) -> Result<(), EnvError> {
        for (what, len, expected) in [
            (
                "VecNormalize state obs_mean",
                state.obs_mean.len(),
                self.obs_dim,
            ),
            (
                "VecNormalize state obs_var",
                state.obs_var.len(),
                self.obs_dim,
            ),
            (
                "VecNormalize state returns",
                state.returns.len(),
                self.num_envs,
            ),
        ] {
            if len != expected {
                return Err(EnvError::WrongLength {
                    what,
                    expected,
                    got: len,
                });
            }
        }
        check_finite("VecNormalize state obs_mean", &state.obs_mean)?;
        check_finite("VecNormalize state obs_var", &state.obs_var)?;
        check_finite("VecNormalize state returns", &state.returns)?;
        let scalars = [
            state.obs_count,
            state.ret_mean,
            state.ret_var,
            state.ret_count,
        ];
        check_finite(
            "VecNormalize state scalars (obs_count, ret_mean, ret_var, ret_count)",
            &scalars,
        )?;
        if state.obs_var.iter().any(|&v| v < 0.0) || state.ret_var < 0.0 {
            return Err(EnvError::InvalidConfig(
                "VecNormalize state has a negative variance".to_string(),
            ));
        }
        if state.obs_count <= 0.0 || state.ret_count <= 0.0 {
            return Err(EnvError::InvalidConfig(format!(
                "VecNormalize state counts must be positive, got obs_count {} and ret_count {}",
                state.obs_count, state.ret_count
            )));
        }
        self.obs_rms = Moments {
            mean: state.obs_mean.clone(),
            var: state.obs_var.clone(),
            count: state.obs_count,
        };
        self.ret_rms = Moments {
            mean: vec![state.ret_mean],
            var: vec![state.ret_var],
            count: state.ret_count,
        };
        self.returns.clone_from(&state.returns);
        Ok(())
    }

    /// `obs_rms.update(batch)` for a float32 `[N, obs_dim]` batch.
    fn update_obs(&mut self, batch: &[f32]) {
        let (n, d) = (self.num_envs, self.obs_dim);
        let count = n as f32;
        if d == 1 {
            // numpy sums a contiguous column pairwise.
            let mean = pairwise_sum(batch) / count;
            self.deviations.clear();
            self.deviations
                .extend(batch.iter().map(|&x| (x - mean) * (x - mean)));
            self.batch_mean[0] = mean;
            self.batch_var[0] = pairwise_sum(&self.deviations) / count;
        } else {
            // Over axis 0 of a C-ordered array, numpy adds row after row.
            let (mean, var) = (&mut self.batch_mean, &mut self.batch_var);
            mean.copy_from_slice(&batch[..d]);
            for row in batch[d..].chunks_exact(d) {
                for (m, &x) in mean.iter_mut().zip(row) {
                    *m += x;
                }
            }
            for m in mean.iter_mut() {
                *m /= count;
            }
            var.fill(0.0);
            for row in batch.chunks_exact(d) {
                for ((v, &m), &x) in var.iter_mut().zip(mean.iter()).zip(row) {
                    *v += (x - m) * (x - m);
                }
            }
            for v in var.iter_mut() {
                *v /= count;
            }
        }
        let (mean, var) = (&self.batch_mean, &self.batch_var);
        // `batch_var * batch_count` is a float32 array times a Python int in
        // SB3, so numpy rounds it to float32.
        self.obs_rms
            .update(n as f64, |j| (mean[j] as f64, (var[j] * count) as f64));
    }

    /// `ret_rms.update(returns)` for the float64 returns of the N envs.
    fn update_returns(&mut self) {
        let count = self.num_envs as f64;
        let mean = pairwise_sum(&self.returns) / count;
        self.return_deviations.clear();
        self.return_deviations
            .extend(self.returns.iter().map(|&r| (r - mean) * (r - mean)));
        let var = pairwise_sum(&self.return_deviations) / count;
        self.ret_rms.update(count, |_| (mean, var * count));
    }

    /// SB3's `_normalize_obs` on float32 rows, computed in float64 and
    /// rounded back (`.astype(np.float32)`).
    fn normalize(&self, obs: &mut [f32]) {
        let clip = self.settings.clip_obs;
        let epsilon = self.settings.epsilon;
        for row in obs.chunks_exact_mut(self.obs_dim) {
            for ((o, &mean), &var) in row
                .iter_mut()
                .zip(&self.obs_rms.mean)
                .zip(&self.obs_rms.var)
            {
                *o = ((*o as f64 - mean) / (var + epsilon).sqrt()).clamp(-clip, clip) as f32;
            }
        }
    }
}

/// The first NaN or infinite value of `values`, as an error.
fn check_finite<T: Copy + Into<f64>>(what: &'static str, values: &[T]) -> Result<(), EnvError> {
    match values.iter().position(|&v| !v.into().is_finite()) {
        Some(index) => Err(EnvError::NonFinite { what, index }),
        None => Ok(()),
    }
}
