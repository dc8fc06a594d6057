//! Actor-critic MLPs in libtorch and the diagonal Gaussian policy.

use tch::{Device, Kind, Tensor, nn};

use crate::ControlError;
use crate::checkpoint::NamedTensor;
use crate::config::{Activation, NetworkConfig};

/// Actor `μ(o)` with a state-independent `log σ`, and critic `V(o_c)`.
///
/// Variable names (= checkpoint tensor names): `actor.layers.{k}.{weight,bias}`,
/// `actor.log_std`, `critic.layers.{k}.{weight,bias}`.
pub struct ActorCritic {
    /// The variables.
    pub vs: nn::VarStore,
    actor: Vec<nn::Linear>,
    critic: Vec<nn::Linear>,
    log_std: Tensor,
    activation: Activation,
    /// Actor input width.
    pub obs_dim: usize,
    /// Critic input width.
    pub critic_obs_dim: usize,
    /// Action width.
    pub action_dim: usize,
}

fn mlp(p: &nn::Path<'_>, input: usize, hidden: &[usize], output: usize) -> Vec<nn::Linear> {
    let mut dims = vec![input];
    dims.extend_from_slice(hidden);
    dims.push(output);
    #[allow(clippy::cast_possible_wrap)]
    dims.windows(2)
        .enumerate()
        .map(|(k, w)| {
            nn::linear(
                p / "layers" / k,
                w[0] as i64,
                w[1] as i64,
                nn::LinearConfig::default(),
            )
        })
        .collect()
}

fn run(layers: &[nn::Linear], act: Activation, x: &Tensor) -> Tensor {
    let mut h = x.shallow_clone();
    let n = layers.len();
    for (k, l) in layers.iter().enumerate() {
        h = nn::Module::forward(l, &h);
        if k + 1 < n {
            h = match act {
                Activation::Elu => h.elu(),
                Activation::Tanh => h.tanh(),
                Activation::Relu => h.relu(),
            };
        }
    }
    h
}

impl ActorCritic {
    /// Fresh networks (PyTorch's default init; `σ = init_noise_std`).
    #[must_use]
    pub fn new(
        cfg: &NetworkConfig,
        obs_dim: usize,
        critic_obs_dim: usize,
        action_dim: usize,
        device: Device,
    ) -> Self {
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let a = root.clone() / "actor";
        let actor = mlp(&a, obs_dim, &cfg.actor_hidden, action_dim);
        #[allow(clippy::cast_possible_wrap)]
        let log_std = a.var(
            "log_std",
            &[action_dim as i64],
            nn::Init::Const(cfg.init_noise_std.max(1e-6).ln()),
        );
        let critic = mlp(&(root / "critic"), critic_obs_dim, &cfg.critic_hidden, 1);
        if (cfg.actor_output_init_scale - 1.0).abs() > f64::EPSILON
            && let Some(last) = actor.last()
        {
            tch::no_grad(|| {
                let mut w = last.ws.shallow_clone();
                let _ = w.g_mul_scalar_(cfg.actor_output_init_scale);
                if let Some(b) = &last.bs {
                    let mut b = b.shallow_clone();
                    let _ = b.zero_();
                }
            });
        }
        Self {
            vs,
            actor,
            critic,
            log_std,
            activation: cfg.activation,
            obs_dim,
            critic_obs_dim,
            action_dim,
        }
    }

    /// Mean action; `obs` [B, obs_dim] → [B, action_dim].
    pub fn actor_mean(&self, obs: &Tensor) -> Tensor {
        run(&self.actor, self.activation, obs)
    }

    /// Value; `critic_obs` [B, critic_obs_dim] → [B].
    pub fn value(&self, critic_obs: &Tensor) -> Tensor {
        run(&self.critic, self.activation, critic_obs).squeeze_dim(-1)
    }

    /// Policy standard deviation [action_dim].
    pub fn std(&self) -> Tensor {
        self.log_std.exp()
    }

    /// Device of the variables.
    #[must_use]
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// All variables, sorted by name.
    #[must_use]
    pub fn named_variables(&self) -> Vec<(String, Tensor)> {
        let mut v: Vec<(String, Tensor)> = self.vs.variables().into_iter().collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// All variables as f32 host tensors (checkpoint form).
    ///
    /// # Errors
    /// [`ControlError::Torch`] when a copy fails.
    pub fn to_named_tensors(&self) -> Result<Vec<NamedTensor>, ControlError> {
        self.named_variables()
            .iter()
            .map(|(n, t)| tensor_to_named(n, t))
            .collect()
    }

    /// The actor as a plain-Rust runtime (the deployment form), with the same weights.
    ///
    /// # Errors
    /// [`ControlError::Torch`] when a copy fails.
    pub fn actor_runtime(&self) -> Result<crate::runtime::ActorRuntime, ControlError> {
        let t = self.to_named_tensors()?;
        let mlp = crate::runtime::Mlp::from_tensors(
            &t,
            "actor",
            self.activation,
            std::path::Path::new("<memory>"),
        )?;
        Ok(crate::runtime::ActorRuntime::new(mlp))
    }

    /// Overwrites the variables from checkpoint tensors (all must be present, same shapes).
    ///
    /// # Errors
    /// [`ControlError::Checkpoint`] naming `origin` on a missing or mis-shaped tensor.
    pub fn load_named_tensors(
        &mut self,
        tensors: &[NamedTensor],
        origin: &std::path::Path,
    ) -> Result<(), ControlError> {
        for (name, mut var) in self.named_variables() {
            let t = tensors.iter().find(|t| t.name == name).ok_or_else(|| {
                ControlError::checkpoint(origin, format!("missing tensor {name}"))
            })?;
            copy_into(&mut var, t, origin)?;
        }
        Ok(())
    }
}

/// Host copy of a tensor.
///
/// # Errors
/// [`ControlError::Torch`].
pub fn tensor_to_named(name: &str, t: &Tensor) -> Result<NamedTensor, ControlError> {
    #[allow(clippy::cast_sign_loss)]
    let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
    let flat = t
        .detach()
        .to_device(Device::Cpu)
        .to_kind(Kind::Float)
        .flatten(0, -1);
    let data = Vec::<f32>::try_from(&flat)?;
    Ok(NamedTensor {
        name: name.to_owned(),
        shape,
        data,
    })
}

/// Copies checkpoint values into an existing variable (no gradient recorded).
///
/// # Errors
/// [`ControlError::Checkpoint`] on a shape mismatch.
pub fn copy_into(
    var: &mut Tensor,
    t: &NamedTensor,
    origin: &std::path::Path,
) -> Result<(), ControlError> {
    #[allow(clippy::cast_sign_loss)]
    let shape: Vec<usize> = var.size().iter().map(|&d| d as usize).collect();
    if shape != t.shape {
        return Err(ControlError::checkpoint(
            origin,
            format!(
                "tensor {} has shape {:?}, model wants {shape:?}",
                t.name, t.shape
            ),
        ));
    }
    #[allow(clippy::cast_possible_wrap)]
    let dims: Vec<i64> = t.shape.iter().map(|&d| d as i64).collect();
    let src = Tensor::from_slice(&t.data)
        .reshape(&dims)
        .to_device(var.device());
    tch::no_grad(|| var.copy_(&src));
    Ok(())
}

/// `log N(a; μ, σ)` summed over the action dimension: [B].
pub fn log_prob(mu: &Tensor, std: &Tensor, a: &Tensor) -> Tensor {
    let var = std.square();
    let lp =
        -((a - mu).square() / (var * 2.0)) - std.log() - 0.5 * (2.0 * std::f64::consts::PI).ln();
    lp.sum_dim_intlist(-1, false, Kind::Float)
}

/// Entropy of the diagonal Gaussian (a scalar, the same for every sample).
pub fn entropy(std: &Tensor) -> Tensor {
    (std.log() + 0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln()).sum(Kind::Float)
}

/// `KL(N(μ_old, σ_old) ‖ N(μ, σ))`, mean over the batch (rsl_rl's adaptive-lr statistic).
pub fn gaussian_kl(mu_old: &Tensor, std_old: &Tensor, mu: &Tensor, std: &Tensor) -> Tensor {
    let k = (std / std_old + 1e-5).log()
        + (std_old.square() + (mu_old - mu).square()) / (std.square() * 2.0)
        - 0.5;
    k.sum_dim_intlist(-1, false, Kind::Float).mean(Kind::Float)
}
