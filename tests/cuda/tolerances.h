// The tolerances of the CUDA-vs-CPU parity tests, with their justification
// (docs/CUDA.md repeats them). u = 2^-24 ~ 6e-8 is the unit roundoff of float32.
//
// Sources of difference, given bit-identical inputs to a stage:
//  - FMA contraction: nvcc fuses a*b+c (one rounding instead of two); the CPU
//    reference fuses only in its x86-64-v3/aarch64 builds, and not in the same
//    places. Each fused operation moves a result by at most 1 u relative.
//  - cbrtf, log2f, tanhf, powf: CUDA's and glibc's differ by up to 1-2 ulp.
//  - exp_neg (pixel_formulas.h) is the same polynomial on both, evaluated with or
//    without FMA: <= 2 u relative; its argument x carries the relative error of
//    the squared distance (<= 2 u), so the weight carries |x| * 2 u, and weights
//    that matter have |x| <= ~10 (w >= 5e-5): <= 2.4e-6 relative.
// Everything else (tap order, normalisation, skipping rules) is the CPU's.
#pragma once

namespace depthcue::cuda::test {

// to_lab: L = 116 f(Y) - 16 and a = 500 (f(X) - f(Y)), b = 200 (f(Y) - f(Z)) with f a
// cube root (1-2 ulp apart between the two libms, ~1.2e-7 at f ~ 1) of a 3-term
// matrix product (FMA on the GPU): |dL| <= 116 * 4 u ~ 3e-5, |da| <= 500 * 8 u ~
// 2.4e-4. Bounds with a 4x margin:
constexpr double kLabL = 2e-4;
constexpr double kLabAB = 1e-3;

// One joint level, image: c_{i+1} = sum w v / sum w with |v| <= 128. A relative
// weight error e moves the average by <= e * max |v - c| <= 2.4e-6 * 256 ~ 6e-4 (worst
// case: all weight on the farthest tap), the 25 accumulations add <= 25 u |v| ~
// 2e-4. Tolerance, in Lab units:
constexpr double kLevelLab = 1e-3;
// The unweighted level: exact weights, only 5 + 5 accumulations of |v| <= 128 with
// and without FMA: <= 10 u * 128 ~ 8e-5.
constexpr double kGaussLab = 2e-4;
// One joint level, disparity (<= ~70 px here): the same weighted-average argument
// with |dq - d| <= 70 px: 2.4e-6 * 70 + 25 u * 70 ~ 3e-4 px. A valid centre switches
// to the outline-refinement average where k' > epsilon: pixels whose exact k'
// (evaluated in double by the test) lies within kDecisionMargin of epsilon may
// take either branch (k' itself carries <= 25 u + 2.4e-6 ~ 4e-6 of rounding) and
// are excluded; their number is reported and bounded.
constexpr double kLevelDisparityPx = 1e-3;
constexpr double kDecisionMargin = 1e-4;
constexpr double kMaxAmbiguousShare = 0.005;
// Masked unweighted disparity level: 25 exact-weight accumulations (separable on the GPU:
// 5 row sums of 5, a different order than the CPU 2-D one): 25 u * 70 ~ 1e-4 px.
constexpr double kMaskedPx = 2e-4;

// Recompose on identical levels: eta = log2 r (1-2 ulp apart: |d eta| <= 1e-6 for
// eta < 8) moves the partial beta by as much; the output moves by d beta times
// (|G_d| + gamma |B_d|) <= 1e-6 * (128 + 2 * 128) ~ 4e-4, plus tanhf/desaturation
// (~1e-7 relative of <= 128) and ~20 accumulations (20 u * 128 ~ 1.5e-4).
constexpr double kRecomposeLab = 2e-3;
// 8-bit output: Lab differences of <= 2e-3 move sRGB by <= ~0.01 level (plus powf's
// last bit), so a channel changes only where it sits on a rounding boundary: at
// most 1 level, on a small share of the values.
constexpr int kMaxByteDiff = 1;
constexpr double kMaxOffByOneShare = 0.01;

// End to end (8-bit sRGB + disparity in, through the DepthCuePipeline interface):
// the stages compound, and a last-bit difference can tip a threshold decision
// (k' > epsilon in the joint pass, in front of / behind the focus plane) at a pixel
// whose value lies on the threshold; the decision's effect then spreads through
// the later levels and U_c. Such pixels are rare (none on smooth scenes, ~1e-5 of
// the pixels on uniform noise) and bounded here by share:
constexpr double kE2eDisparityPx = 1e-3;
constexpr double kE2eDisparityOutlierShare = 2e-4;
constexpr double kE2eByteOutlierShare = 1e-3;  // channel values off by more than 1 level

}  // namespace depthcue::cuda::test
