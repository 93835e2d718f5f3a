//! The Q-network of the paper's Fig. 3: six inception-style parallel-convolution blocks with two
//! residual additions, then a fully connected head with one Q-value per gesture.
//!
//! Each block runs, side by side, a 1×1 convolution, 1×1 → 3×3, 1×1 → 5×5 and 3×3 max-pool →
//! 1×1, each with F filters and ReLU, concatenated to 4F channels. Residuals: block 1's output is
//! added to block 3's, and that sum to block 5's. Activations are channel-last (NHWC) inside the
//! network, and each block is one operation ([`InceptionOp`]: the three 1×1 convolutions that
//! read the block input fused into one, every convolution computed directly by [`ConvNhwc`],
//! bias and ReLU in place, its own backward), with the block's variables as they always were.
//! The head is ReLU → flatten → linear(13·24·4F → 6)
//! as Fig. 3 draws it ([`Head::Dense`]), or ReLU → mean over the 24 time frames → linear(13·4F → 6)
//! ([`Head::TimePooled`], what the supervised preset trains: see [`Head`]).

use super::block::InceptionOp;
use super::ops::{portable_kernels_forced, ConvNhwc};
#[cfg(test)]
use super::ops::{BiasRelu, MaxPool3};
use crate::gesture::GESTURE_COUNT;
use candle_core::{DType, Device, Module, Result, Tensor, D};
use candle_nn::{Init, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

/// What the last block's activations go through before the linear layer that gives the six
/// Q-values.
///
/// Why two: the paper's Fig. 3 flattens all 13 × 24 × 4F activations into the linear layer
/// (60 k of the network's 79 k values at F = 8), so the head can tie a gesture to *where in the
/// window* a feature sits. With ~72 training takes a user, that fits the training sessions and
/// generalises worse to a new session than averaging over the window's time frames first, which
/// keeps each frequency band's per-filter level (what EMG gestures differ in) and drops its
/// timing. Measured on the shared real data (README → Recognition): recognition 3–5 points
/// higher in every pairing measured; the curated participants from 100 / 94.4 / 91.7 % (dense,
/// 4 epochs) to 100 / 100 / 91.7–97.2 % (time-pooled, 8 epochs, over four runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Head {
    /// Fig. 3 as drawn: flatten → linear(bins · frames · 4F → 6). What profiles without a
    /// `head` field were trained with.
    #[default]
    #[value(help = "Fig. 3's head: every activation flattened into the linear layer")]
    Dense,
    /// Mean over the time frames → linear(bins · 4F → 6).
    #[value(help = "The activations averaged over the window's time frames first")]
    TimePooled,
}

impl Head {
    /// The command-line / TOML name.
    pub fn name(self) -> &'static str {
        match self {
            Head::Dense => "dense",
            Head::TimePooled => "time-pooled",
        }
    }

    /// Parses [`Head::name`]; the error lists the choices.
    pub fn parse(text: &str) -> std::result::Result<Head, String> {
        match text {
            "dense" => Ok(Head::Dense),
            "time-pooled" => Ok(Head::TimePooled),
            other => Err(format!("head `{other}` is not one of: dense, time-pooled")),
        }
    }
}

/// Shape of the network: input channels (12, or 8 without IMU), filters per branch, the
/// observation's size and the head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetConfig {
    /// Observation channels: 12 (EMG + quaternion) or 8 (EMG only).
    pub in_channels: usize,
    /// Filters per branch F; a block outputs 4F channels.
    pub filters: usize,
    /// Frequency bins of the observation (13).
    pub bins: usize,
    /// Time frames of the observation (24).
    pub frames: usize,
    /// What precedes the linear layer (absent in a profile = [`Head::Dense`], as before it
    /// existed).
    #[serde(default)]
    pub head: Head,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            in_channels: 12,
            filters: 8,
            bins: 13,
            frames: 24,
            head: Head::Dense,
        }
    }
}

/// The variables of one convolution with "same" padding and stride 1 on NHWC input (the
/// block's [`InceptionOp`] computes it).
#[derive(Debug, Clone)]
struct Conv {
    /// `[out, k·k·in]`, rows laid out (dy, dx, c) like [`Im2Col`]'s columns.
    weight: Tensor,
    bias: Tensor,
    #[cfg(test)]
    k: usize,
}

impl Conv {
    fn new(k: usize, inp: usize, out: usize, vb: VarBuilder) -> Result<Conv> {
        let fan_in = (k * k * inp) as f64;
        // He-normal initialisation for ReLU layers.
        let weight = vb.get_with_hints(
            (out, k * k * inp),
            "weight",
            Init::Randn {
                mean: 0.0,
                stdev: (2.0 / fan_in).sqrt(),
            },
        )?;
        let bias = vb.get_with_hints(out, "bias", Init::Const(0.0))?;
        Ok(Conv {
            weight,
            bias,
            #[cfg(test)]
            k,
        })
    }

    /// `relu(conv(x) + bias)`: every convolution of the blocks ends in a ReLU.
    #[cfg(test)]
    fn forward_relu(&self, x: &Tensor) -> Result<Tensor> {
        let (n, h, w, c) = x.dims4()?;
        let x = x.contiguous()?;
        let pre = if self.k == 1 && !portable_kernels_forced() {
            x.reshape((n * h * w, c))?.matmul(&self.weight.t()?)?
        } else {
            x.apply_op2(&self.weight, ConvNhwc { k: self.k })?
        };
        pre.apply_op2(&self.bias, BiasRelu)?
            .reshape((n, h, w, self.weight.dim(0)?))
    }
}

#[derive(Debug, Clone)]
struct Inception {
    /// The three 1×1 convolutions reading the block input, fused: [branch 1 | 3×3 reduce | 5×5 reduce].
    reduce: Conv,
    conv3: Conv,
    conv5: Conv,
    pool_proj: Conv,
    filters: usize,
    /// Whether this block reads the observation (the first): its input gradient is not needed.
    reads_observation: bool,
}

impl Inception {
    fn new(inp: usize, f: usize, reads_observation: bool, vb: VarBuilder) -> Result<Inception> {
        Ok(Inception {
            reduce: Conv::new(1, inp, 3 * f, vb.pp("reduce"))?,
            conv3: Conv::new(3, f, f, vb.pp("conv3"))?,
            conv5: Conv::new(5, f, f, vb.pp("conv5"))?,
            pool_proj: Conv::new(1, inp, f, vb.pp("pool_proj"))?,
            filters: f,
            reads_observation,
        })
    }

    /// The block's eight variables in [`InceptionOp::parameters`]'s order.
    fn variables(&self) -> [&Tensor; 8] {
        [
            &self.reduce.weight,
            &self.reduce.bias,
            &self.conv3.weight,
            &self.conv3.bias,
            &self.conv5.weight,
            &self.conv5.bias,
            &self.pool_proj.weight,
            &self.pool_proj.bias,
        ]
    }

    /// The block as one operation ([`InceptionOp`]).
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let params = InceptionOp::parameters(self.variables())?;
        let inp = x.dim(3)?;
        x.contiguous()?.apply_op2(
            &params,
            InceptionOp::new(inp, self.filters, !self.reads_observation),
        )
    }

    /// The same block as a graph of candle operations: what [`InceptionOp`] is tested against.
    #[cfg(test)]
    fn forward_graph(&self, x: &Tensor) -> Result<Tensor> {
        let f = self.filters;
        let r = self.reduce.forward_relu(x)?;
        let b1 = r.narrow(3, 0, f)?;
        let b2 = self.conv3.forward_relu(&r.narrow(3, f, f)?)?;
        let b3 = self.conv5.forward_relu(&r.narrow(3, 2 * f, f)?)?;
        let b4 = self
            .pool_proj
            .forward_relu(&x.contiguous()?.apply_op1(MaxPool3)?)?;
        Tensor::cat(&[&b1, &b2, &b3, &b4], 3)
    }
}

/// The CNN Q-network: observations `[N, C, 13, 24]` (the Featurizer's channel-major layout) in,
/// Q-values `[N, 6]` out.
#[derive(Debug, Clone)]
pub struct QNetwork {
    config: NetConfig,
    blocks: Vec<Inception>,
    head: candle_nn::Linear,
    /// For [`Head::TimePooled`]: the constant `[frames · 4F, 4F]` matrix of stacked identities
    /// divided by the frame count, so the mean over frames of each bin's `[frames, 4F]` row is
    /// one matrix product (candle's reduction over a middle axis took 0.1 ms a window).
    time_mean: Option<Tensor>,
    /// `time_mean` transposed (`[4F, frames · 4F]`, contiguous): the weight of the same mean
    /// as a 1×1 [`ConvNhwc`] when the portable kernels are forced.
    time_mean_t: Option<Tensor>,
}

/// `x · wᵀ` for `x: [M, K]` and `w: [N, K]` (contiguous) as `[M, N]`, through the portable
/// 1×1 [`ConvNhwc`]: what the network's matrix products are when the portable kernels are
/// forced. candle's `matmul` (gemm) picks its kernel (FMA, AVX-512, NEON or scalar) and how it
/// splits the K sum (from the cache sizes) on the machine it runs on, so its last bits differ
/// between CPUs, and a trained model's digits with them; this one sums in one fixed order,
/// the same bits on any CPU.
fn portable_matmul_t(x: &Tensor, w: &Tensor) -> Result<Tensor> {
    let (m, k) = x.dims2()?;
    x.contiguous()?
        .reshape((m, 1, 1, k))?
        .apply_op2(w, ConvNhwc { k: 1 })
}

impl QNetwork {
    /// Builds the network's variables through `vb` (fresh, or to be overwritten by a load).
    pub fn new(config: NetConfig, vb: VarBuilder) -> Result<QNetwork> {
        let width = 4 * config.filters;
        let mut blocks = Vec::with_capacity(6);
        for i in 0..6 {
            let inp = if i == 0 { config.in_channels } else { width };
            blocks.push(Inception::new(
                inp,
                config.filters,
                i == 0,
                vb.pp(format!("block{}", i + 1)),
            )?);
        }
        let features = match config.head {
            Head::Dense => config.bins * config.frames * width,
            Head::TimePooled => config.bins * width,
        };
        let head = candle_nn::linear(features, GESTURE_COUNT, vb.pp("head"))?;
        let time_mean = match config.head {
            Head::Dense => None,
            Head::TimePooled => {
                let eye = Tensor::eye(width, DType::F32, vb.device())?;
                let stacked = Tensor::cat(&vec![&eye; config.frames], 0)?;
                Some((stacked / config.frames as f64)?)
            }
        };
        let time_mean_t = match &time_mean {
            Some(m) => Some(m.t()?.contiguous()?),
            None => None,
        };
        Ok(QNetwork {
            config,
            blocks,
            head,
            time_mean,
            time_mean_t,
        })
    }

    /// A fresh network with its own variable map on the CPU.
    pub fn fresh(config: NetConfig) -> Result<(QNetwork, VarMap)> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let net = QNetwork::new(config, vb)?;
        Ok((net, varmap))
    }

    /// The configuration it was built with.
    pub fn config(&self) -> NetConfig {
        self.config
    }

    /// Q-values for a batch of observations `[N, C, bins, frames]`.
    pub fn forward(&self, obs: &Tensor) -> Result<Tensor> {
        self.forward_with(obs, Inception::forward)
    }

    /// [`QNetwork::forward`] with the blocks as graphs of candle operations (the reference).
    #[cfg(test)]
    fn forward_graph(&self, obs: &Tensor) -> Result<Tensor> {
        self.forward_with(obs, Inception::forward_graph)
    }

    fn forward_with(
        &self,
        obs: &Tensor,
        block: impl Fn(&Inception, &Tensor) -> Result<Tensor>,
    ) -> Result<Tensor> {
        let x = obs.permute((0, 2, 3, 1))?.contiguous()?;
        let o1 = block(&self.blocks[0], &x)?;
        let o2 = block(&self.blocks[1], &o1)?;
        let o3 = (block(&self.blocks[2], &o2)? + &o1)?;
        let o4 = block(&self.blocks[3], &o3)?;
        let o5 = (block(&self.blocks[4], &o4)? + &o3)?;
        let o6 = block(&self.blocks[5], &o5)?.relu()?;
        let n = o6.dim(0)?;
        // NHWC: dim 2 is the time frames.
        let portable = portable_kernels_forced();
        let o6 = match (&self.time_mean, &self.time_mean_t) {
            (Some(m), Some(mt)) => {
                let (_, h, w, c) = o6.dims4()?;
                let rows = o6.reshape((n * h, w * c))?;
                if portable {
                    portable_matmul_t(&rows, mt)?
                } else {
                    rows.matmul(m)?
                }
            }
            _ => o6,
        };
        let flat = o6.reshape((n, ()))?;
        match (portable, self.head.bias()) {
            (true, Some(bias)) => portable_matmul_t(&flat, self.head.weight())?.broadcast_add(bias),
            _ => self.head.forward(&flat),
        }
    }

    /// Greedy gesture indices for a batch: argmax of the Q-values.
    pub fn greedy(&self, obs: &Tensor) -> Result<Vec<u32>> {
        self.forward(obs)?.argmax(D::Minus1)?.to_vec1::<u32>()
    }
}

/// Number of trainable values in a variable map.
pub fn parameter_count(varmap: &VarMap) -> usize {
    varmap.all_vars().iter().map(|v| v.elem_count()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_and_parameter_count() {
        let cfg = NetConfig {
            in_channels: 8,
            filters: 4,
            ..NetConfig::default()
        };
        let (net, varmap) = QNetwork::fresh(cfg).unwrap();
        let x = Tensor::zeros((3, 8, 13, 24), DType::F32, &Device::Cpu).unwrap();
        let q = net.forward(&x).unwrap();
        assert_eq!(q.dims(), &[3, 6]);
        // 6 blocks + head; the head alone is 13·24·16·6 + 6.
        let n = parameter_count(&varmap);
        assert!(n > 13 * 24 * 16 * 6, "{n}");
        assert_eq!(varmap.all_vars().len(), 6 * 4 * 2 + 2);
    }

    /// Every variable's gradient of Σ q² through `forward`, in name order.
    fn gradients_of(varmap: &VarMap, q: &Tensor) -> Vec<(String, Tensor)> {
        let grads = q.sqr().unwrap().sum_all().unwrap().backward().unwrap();
        super::super::train::vars_by_name(varmap)
            .unwrap()
            .into_iter()
            .map(|(name, v)| (name, grads.get(v.as_tensor()).unwrap().clone()))
            .collect()
    }

    fn assert_close(a: &Tensor, b: &Tensor, what: &str) {
        super::super::ops::assert_close_to_scale(a, b, 1e-4, 1.0, what);
    }

    /// `a` equals `b` to the bit.
    fn assert_exact(a: &Tensor, b: &Tensor, what: &str) {
        let d = super::super::ops::max_abs_diff(a, b);
        assert!(d == 0.0, "{what}: differs by {d}");
    }

    #[test]
    fn the_fused_blocks_equal_the_graph_forward_and_backward() {
        // The network as it runs (the kernels this process uses), both heads, 12 and 8
        // channels, F = 8 and an odd F: Q-values and every variable's gradient.
        let mut rng = crate::rng::Rng::new(11);
        for (in_channels, filters, head) in [(12, 8, Head::TimePooled), (8, 3, Head::Dense)] {
            let cfg = NetConfig {
                in_channels,
                filters,
                head,
                ..NetConfig::default()
            };
            let (net, varmap) = QNetwork::fresh(cfg).unwrap();
            super::super::train::seed_weights(&varmap, 7).unwrap();
            let x = uniform(&mut rng, 0.0, 2.0, &[3, in_channels, 13, 24]);
            let (q_fused, q_graph) = (net.forward(&x).unwrap(), net.forward_graph(&x).unwrap());
            assert_close(&q_fused, &q_graph, "Q-values");
            let (g_fused, g_graph) = (
                gradients_of(&varmap, &q_fused),
                gradients_of(&varmap, &q_graph),
            );
            assert_eq!(g_fused.len(), 6 * 8 + 2);
            for ((name, a), (_, b)) in g_fused.iter().zip(&g_graph) {
                assert_close(a, b, name);
            }
        }
    }

    /// Values drawn uniformly from `[lo, hi)`, shaped `dims`: seeded, so a failure repeats.
    fn uniform(rng: &mut crate::rng::Rng, lo: f32, hi: f32, dims: &[usize]) -> Tensor {
        let n: usize = dims.iter().product();
        let v: Vec<f32> = (0..n)
            .map(|_| lo + (hi - lo) * rng.uniform() as f32)
            .collect();
        Tensor::from_vec(v, dims, &Device::Cpu).unwrap()
    }

    /// `n` values `k / 2^bits` for `k` drawn from `lo..=hi`, shaped `dims`.
    fn dyadic(rng: &mut crate::rng::Rng, lo: i32, hi: i32, bits: i32, dims: &[usize]) -> Tensor {
        let n: usize = dims.iter().product();
        let span = (hi - lo + 1) as usize;
        let v: Vec<f32> = (0..n)
            .map(|_| (lo + rng.range(0, span) as i32) as f32 / (1 << bits) as f32)
            .collect();
        Tensor::from_vec(v, dims, &Device::Cpu).unwrap()
    }

    #[test]
    fn the_fused_block_equals_the_graph_on_both_kernel_paths() {
        // One block's output and gradients, the AVX2 + FMA kernels and the portable ones,
        // against the graph of candle operations, to the bit. Every input, weight and output gradient is a
        // multiple of a power of two small enough that every sum is exact in f32 in any order,
        // and every bias an odd multiple of half the step of what it is added to, so no
        // activation is ever 0: a ReLU's mask is the same on every path and every CPU (with
        // random floats one pre-activation within rounding of 0 flips one unit's gradient, and
        // the test failed about once in a few hundred runs). The input's values repeat, so the
        // max-pool's ties are exercised too.
        let (net, varmap) = QNetwork::fresh(NetConfig {
            in_channels: 12,
            filters: 8,
            ..NetConfig::default()
        })
        .unwrap();
        let mut rng = crate::rng::Rng::new(3);
        for (name, var) in super::super::train::vars_by_name(&varmap).unwrap() {
            let dims = var.dims().to_vec();
            let value = if !name.ends_with("bias") {
                // Weights in [-1/2, 1/2], steps of 1/8.
                dyadic(&mut rng, -4, 4, 3, &dims)
            } else if name.contains("conv") {
                // Added to sums of steps of 2^-9: odd multiples of 2^-10 in (-1, 1).
                (dyadic(&mut rng, -512, 511, 9, &dims) + 1.0 / 1024.0).unwrap()
            } else {
                // Added to sums of steps of 2^-5: odd multiples of 2^-6 in (-1/4, 1/4).
                (dyadic(&mut rng, -8, 7, 5, &dims) + 1.0 / 64.0).unwrap()
            };
            var.set(&value).unwrap();
        }
        let block = &net.blocks[1];
        // The input in {0, 1/4, 1/2, 3/4}.
        let x =
            candle_core::Var::from_tensor(&dyadic(&mut rng, 0, 3, 2, &[2, 13, 24, 32])).unwrap();
        let y = block.forward_graph(x.as_tensor()).unwrap();
        // The output's gradient in [-1, 1], steps of 1/4.
        let g = dyadic(&mut rng, -4, 4, 2, y.dims());
        let grads = (&y * &g).unwrap().sum_all().unwrap().backward().unwrap();
        let params = InceptionOp::parameters(block.variables()).unwrap();
        let want_gp =
            InceptionOp::parameters(block.variables().map(|v| grads.get(v).unwrap())).unwrap();
        let xv = x
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let pv = params.to_vec1::<f32>().unwrap();
        let gv = g.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let op = InceptionOp::new(32, 8, true);
        for portable in [false, true] {
            let dims = (2, 13, 24, 32);
            let (out, saved) = op.compute(&xv, &pv, dims, portable);
            let (gx, gp) = op.gradients(&xv, &pv, &gv, &saved, dims, portable);
            let t = |v: Vec<f32>, like: &Tensor| {
                Tensor::from_vec(v, like.shape(), &Device::Cpu).unwrap()
            };
            assert_exact(&t(out, &y), &y, "output");
            assert_exact(
                &t(gx.unwrap(), x.as_tensor()),
                grads.get(x.as_tensor()).unwrap(),
                "input gradient",
            );
            assert_exact(&t(gp, &want_gp), &want_gp, "parameter gradient");
        }
    }

    #[test]
    fn the_portable_product_is_the_matrix_product() {
        // The shapes the network multiplies: a fused 1×1 convolution over pixels, the time
        // mean, the dense head's long sums.
        let mut rng = crate::rng::Rng::new(5);
        for (m, k, n) in [
            (2 * 13 * 24, 8, 12),
            (26, 24 * 16, 16),
            (3, 13 * 24 * 16, 6),
        ] {
            let x = uniform(&mut rng, -1.0, 1.0, &[m, k]);
            let w = uniform(&mut rng, -1.0, 1.0, &[n, k]);
            let portable = portable_matmul_t(&x, &w).unwrap();
            let gemm = x.matmul(&w.t().unwrap()).unwrap();
            assert_eq!(portable.dims(), &[m, n]);
            let diff = super::super::ops::max_abs_diff(&portable, &gemm);
            assert!(diff < 1e-5 * (k as f32).sqrt(), "{m}×{k}×{n}: {diff}");
        }
    }

    #[test]
    fn the_time_pooled_head_averages_over_frames() {
        let cfg = NetConfig {
            in_channels: 8,
            filters: 4,
            head: Head::TimePooled,
            ..NetConfig::default()
        };
        let (net, varmap) = QNetwork::fresh(cfg).unwrap();
        let dense = QNetwork::fresh(NetConfig {
            head: Head::Dense,
            ..cfg
        })
        .unwrap()
        .1;
        // The head is 13·16·6 + 6 instead of 13·24·16·6 + 6.
        assert_eq!(
            parameter_count(&dense) - parameter_count(&varmap),
            13 * 24 * 16 * 6 - 13 * 16 * 6
        );
        let mut rng = crate::rng::Rng::new(7);
        let x = uniform(&mut rng, 0.0, 1.0, &[3, 8, 13, 24]);
        assert_eq!(net.forward(&x).unwrap().dims(), &[3, 6]);
        // The pooling matrix gives the mean over frames of NHWC activations.
        let a = uniform(&mut rng, 0.0, 1.0, &[2, 13, 24, 16]);
        let m = net.time_mean.as_ref().unwrap();
        let pooled = a.reshape((26, 24 * 16)).unwrap().matmul(m).unwrap();
        let mean = a.mean(2).unwrap().reshape((26, 16)).unwrap();
        let diff = super::super::ops::max_abs_diff(&pooled, &mean);
        assert!(diff < 1e-6, "{diff}");
    }

    #[test]
    fn a_network_table_without_a_head_is_the_dense_one() {
        let cfg: NetConfig =
            toml::from_str("in_channels = 8\nfilters = 8\nbins = 13\nframes = 24\n").unwrap();
        assert_eq!(cfg.head, Head::Dense);
        let pooled = NetConfig {
            head: Head::TimePooled,
            ..cfg
        };
        let text = toml::to_string(&pooled).unwrap();
        assert!(text.contains("head = \"time-pooled\""), "{text}");
        assert_eq!(toml::from_str::<NetConfig>(&text).unwrap(), pooled);
    }

    #[test]
    fn head_names_round_trip() {
        for h in [Head::Dense, Head::TimePooled] {
            assert_eq!(Head::parse(h.name()), Ok(h));
        }
        assert!(Head::parse("pooled")
            .unwrap_err()
            .contains("dense, time-pooled"));
    }
}
