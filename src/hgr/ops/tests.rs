use super::*;
use candle_core::{Device, Var};

fn numeric_grad(
    f: impl Fn(&Tensor) -> f32,
    x: &[f32],
    shape: (usize, usize, usize, usize),
) -> Vec<f32> {
    let eps = 1e-2f32;
    (0..x.len())
        .map(|i| {
            let mut p = x.to_vec();
            p[i] += eps;
            let mut m = x.to_vec();
            m[i] -= eps;
            let tp = Tensor::from_vec(p, shape, &Device::Cpu).unwrap();
            let tm = Tensor::from_vec(m, shape, &Device::Cpu).unwrap();
            (f(&tp) - f(&tm)) / (2.0 * eps)
        })
        .collect()
}

#[test]
fn im2col_matmul_equals_candle_conv2d_and_gradients_check() {
    let dev = Device::Cpu;
    let (n, h, w, c, o, k) = (2, 4, 5, 3, 2, 3);
    let x: Vec<f32> = (0..n * h * w * c)
        .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
        .collect();
    let wt: Vec<f32> = (0..o * c * k * k)
        .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
        .collect();
    // candle's own conv2d in NCHW with weight [O, C, k, k] as the reference.
    let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
    let wr = Tensor::from_vec(wt.clone(), (o, c, k, k), &dev).unwrap();
    let reference = xt
        .permute((0, 3, 1, 2))
        .unwrap()
        .contiguous()
        .unwrap()
        .conv2d(&wr, 1, 1, 1, 1)
        .unwrap()
        .permute((0, 2, 3, 1))
        .unwrap()
        .contiguous()
        .unwrap();
    // Ours: im2col rows (dy, dx, c) times the weight laid out [(dy, dx, c), O].
    let wm = wr
        .permute((2, 3, 1, 0))
        .unwrap()
        .contiguous()
        .unwrap()
        .reshape((k * k * c, o))
        .unwrap();
    let ours = xt
        .apply_op1(Im2Col { k })
        .unwrap()
        .matmul(&wm)
        .unwrap()
        .reshape((n, h, w, o))
        .unwrap();
    let diff = max_abs_diff(&reference, &ours);
    assert!(diff < 1e-5, "conv mismatch {diff}");
    // Gradient of sum(im2col(x)·m)² against finite differences.
    let loss = |t: &Tensor| -> f32 {
        t.apply_op1(Im2Col { k })
            .unwrap()
            .matmul(&wm)
            .unwrap()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .to_scalar()
            .unwrap()
    };
    let var = Var::from_tensor(&xt).unwrap();
    let l = var
        .as_tensor()
        .apply_op1(Im2Col { k })
        .unwrap()
        .matmul(&wm)
        .unwrap()
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap();
    let grads = l.backward().unwrap();
    let g = grads
        .get(var.as_tensor())
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    let num = numeric_grad(loss, &x, (n, h, w, c));
    for (a, b) in g.iter().zip(&num) {
        assert!((a - b).abs() < 2e-2 * b.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn maxpool_forward_and_gradient() {
    let dev = Device::Cpu;
    let (n, h, w, c) = (1, 3, 4, 2);
    let x: Vec<f32> = (0..n * h * w * c)
        .map(|i| ((i * 29 % 31) as f32) / 5.0)
        .collect();
    let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
    let y = xt
        .apply_op1(MaxPool3)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    // Pixel (1, 1), channel 0: the maximum of its 3×3 neighbourhood.
    let at = |yy: usize, xx: usize, ch: usize| x[(yy * w + xx) * c + ch];
    let expect = (0..3)
        .flat_map(|yy| (0..3).map(move |xx| (yy, xx)))
        .map(|(yy, xx)| at(yy, xx, 0))
        .fold(f32::MIN, f32::max);
    assert_eq!(y[(w + 1) * c], expect);
    let var = Var::from_tensor(&xt).unwrap();
    let l = var
        .as_tensor()
        .apply_op1(MaxPool3)
        .unwrap()
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap();
    let g = l
        .backward()
        .unwrap()
        .get(var.as_tensor())
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    let loss = |t: &Tensor| -> f32 {
        t.apply_op1(MaxPool3)
            .unwrap()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .to_scalar()
            .unwrap()
    };
    let num = numeric_grad(loss, &x, (n, h, w, c));
    for (a, b) in g.iter().zip(&num) {
        assert!((a - b).abs() < 2e-2 * b.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn separable_maxpool_equals_the_3x3_window_on_every_shape() {
    let dev = Device::Cpu;
    for (n, h, w, c) in [
        (2, 5, 7, 3),
        (1, 1, 4, 2),
        (1, 3, 1, 1),
        (1, 1, 1, 5),
        (3, 13, 24, 8),
    ] {
        let x: Vec<f32> = (0..n * h * w * c)
            .map(|i| ((i * 7919 % 101) as f32 - 50.0) / 9.0)
            .collect();
        let y = Tensor::from_vec(x.clone(), (n, h, w, c), &dev)
            .unwrap()
            .apply_op1(MaxPool3)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let (brute, winners) = MaxPool3::argmax(&x, (n, h, w, c));
        assert_eq!(y, brute, "{n}x{h}x{w}x{c}");
        // The backward routing on ReLU-like input (many tied zeros) equals routing each
        // gradient to the argmax's winner.
        let relu: Vec<f32> = x.iter().map(|v| v.max(0.0).floor()).collect();
        let (pooled, winners_relu) = MaxPool3::argmax(&relu, (n, h, w, c));
        let g: Vec<f32> = (0..x.len()).map(|i| 1.0 + (i % 7) as f32).collect();
        let mut expect = vec![0.0f32; x.len()];
        for (gi, &wi) in g.iter().zip(&winners_relu) {
            expect[wi as usize] += gi;
        }
        assert_eq!(MaxPool3::route(&relu, &pooled, &g, (n, h, w, c)), expect);
        // The plain build gives the same bits as the one this CPU picks (AVX2 where it can).
        assert_eq!(MaxPool3::route_in(&relu, &pooled, &g, (n, h, w, c)), expect);
        let _ = winners;
    }
}

#[test]
fn bias_relu_forward_and_gradients() {
    let dev = Device::Cpu;
    let (m, c) = (5, 3);
    let x: Vec<f32> = (0..m * c)
        .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
        .collect();
    let b = vec![0.3f32, -0.7, 0.1];
    let xt = Tensor::from_vec(x.clone(), (m, c), &dev).unwrap();
    let bt = Tensor::from_vec(b.clone(), c, &dev).unwrap();
    let ours = xt.apply_op2(&bt, BiasRelu).unwrap();
    let reference = xt.broadcast_add(&bt).unwrap().relu().unwrap();
    assert_eq!(
        ours.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        reference.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    );
    // Gradients of sum(out · k) against candle's own ops.
    let k = Tensor::from_vec(
        (0..m * c).map(|i| i as f32 - 4.0).collect::<Vec<_>>(),
        (m, c),
        &dev,
    )
    .unwrap();
    let (vx, vb) = (
        Var::from_tensor(&xt).unwrap(),
        Var::from_tensor(&bt).unwrap(),
    );
    let grads = |fused: bool| {
        let y = if fused {
            vx.as_tensor().apply_op2(vb.as_tensor(), BiasRelu).unwrap()
        } else {
            vx.as_tensor()
                .broadcast_add(vb.as_tensor())
                .unwrap()
                .relu()
                .unwrap()
        };
        let g = (y * &k).unwrap().sum_all().unwrap().backward().unwrap();
        let v = |t: &Tensor| {
            g.get(t)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        (v(vx.as_tensor()), v(vb.as_tensor()))
    };
    assert_eq!(grads(true), grads(false));
}

#[test]
fn the_convolution_gives_the_same_bits_on_any_number_of_threads() {
    // The images (forward) and the kernel taps (weight gradient) are split over the pool's
    // threads; each sum is the same sequence whatever the split.
    for (n, h, w, c, o, k) in [(5, 13, 24, 8, 8, 5), (3, 4, 11, 3, 12, 3)] {
        let x: Vec<f32> = (0..n * h * w * c)
            .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
            .collect();
        let wv: Vec<f32> = (0..o * k * k * c)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
            .collect();
        let g: Vec<f32> = (0..n * h * w * o)
            .map(|i| ((i * 29 % 19) as f32 - 9.0) / 5.0)
            .collect();
        let op = ConvNhwc { k };
        let dims = (n, h, w, c);
        let run = |threads: usize, portable: bool| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let y = op.forward(&x, &wv, dims, o, portable);
                let (gx, gw) = op.backward(&x, &wv, &g, dims, o, portable);
                (y, gx, gw)
            })
        };
        for portable in [false, true] {
            let one = run(1, portable);
            for threads in [2, 3, 7] {
                assert!(run(threads, portable) == one, "{threads} threads, {k}×{k}");
            }
        }
    }
}

#[test]
fn direct_convolution_equals_im2col_matmul_both_kernels_and_gradients() {
    let dev = Device::Cpu;
    for (n, h, w, c, o, k) in [
        (2, 4, 5, 3, 2, 3),
        (1, 13, 24, 8, 8, 5),
        (3, 2, 1, 2, 5, 5),
        (2, 3, 20, 5, 12, 3),
        (1, 2, 17, 4, 6, 1),
    ] {
        let x: Vec<f32> = (0..n * h * w * c)
            .map(|i| ((i * 37 % 23) as f32 - 11.0) / 7.0)
            .collect();
        let wv: Vec<f32> = (0..o * k * k * c)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) / 9.0)
            .collect();
        let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
        let wt = Tensor::from_vec(wv.clone(), (o, k * k * c), &dev).unwrap();
        let reference = xt
            .apply_op1(Im2Col { k })
            .unwrap()
            .matmul(&wt.t().unwrap())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let op = ConvNhwc { k };
        let fast = xt
            .apply_op2(&wt, op)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let dims = (n, h, w, c);
        let portable = op.forward(&x, &wv, dims, o, true);
        for ((a, b), p) in reference.iter().zip(&fast).zip(&portable) {
            assert!((a - b).abs() < 1e-4 && (a - p).abs() < 1e-4, "{a} {b} {p}");
        }
        // Both backward kernels (on x86 with AVX2 + FMA the first is the fused one).
        let g: Vec<f32> = (0..n * h * w * o)
            .map(|i| ((i * 29 % 19) as f32 - 9.0) / 5.0)
            .collect();
        let (gx_f, gw_f) = op.backward(&x, &wv, &g, dims, o, false);
        let (gx_p, gw_p) = op.backward(&x, &wv, &g, dims, o, true);
        assert_eq!((gx_f.len(), gw_f.len()), (x.len(), wv.len()));
        for (a, b) in gx_f.iter().zip(&gx_p).chain(gw_f.iter().zip(&gw_p)) {
            assert!((a - b).abs() < 1e-4 * b.abs().max(1.0), "{a} vs {b}");
        }
        // Gradients against the im2col + matmul graph.
        let (vx, vw) = (
            Var::from_tensor(&xt).unwrap(),
            Var::from_tensor(&wt).unwrap(),
        );
        let grads = |direct: bool| {
            let y = if direct {
                vx.as_tensor().apply_op2(vw.as_tensor(), op).unwrap()
            } else {
                vx.as_tensor()
                    .apply_op1(Im2Col { k })
                    .unwrap()
                    .matmul(&vw.as_tensor().t().unwrap())
                    .unwrap()
            };
            let g = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            let v = |t: &Tensor| {
                g.get(t)
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap()
            };
            (v(vx.as_tensor()), v(vw.as_tensor()))
        };
        let (gx_d, gw_d) = grads(true);
        let (gx_r, gw_r) = grads(false);
        for (a, b) in gx_d.iter().zip(&gx_r).chain(gw_d.iter().zip(&gw_r)) {
            assert!((a - b).abs() < 1e-3 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
