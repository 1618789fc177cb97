//! The square root, on the FPU's own instruction where the core runs on a hard-float Arm.
//!
//! `libm::sqrtf` is a software routine on Arm (it uses the hardware only on x86-64 SSE2,
//! AArch64 and wasm), and a `no_std` crate on stable Rust has no other way to reach `VSQRT.F32`.
//! IEEE 754 requires the square root to be correctly rounded, so `VSQRT.F32` on the Cortex-M7
//! and `sqrtss` (through libm) on x86-64 return the same bits: the Cortex-M7 harness checks it.
//!
//! Also [`clamp`]: `f32::clamp` asserts `min <= max` at run time, which leaves a panic branch
//! on the control path wherever the bounds are not constants.

use nalgebra::Vector2;

/// `x` limited to `[lo, hi]`: `f32::clamp` without its assertion, the same two comparisons in
/// the same order, so the same bits whenever `lo <= hi` (a validated configuration's limits, a
/// slew step), and no panic branch when they are not.
#[inline]
pub(crate) fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    let mut x = x;
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

/// √x, correctly rounded.
#[inline]
pub(crate) fn sqrtf(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        vsqrt(x)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

/// `VSQRT.F32` on `s0`, saved and restored around it: stable Rust does not hand FPU registers
/// to `asm!` on this target (the `sreg` class needs the unstable `vfp2` feature), so the operands
/// travel through core registers.
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[inline]
fn vsqrt(x: f32) -> f32 {
    let root: u32;
    // SAFETY: `s0` is pushed before and popped after its use, so no register the compiler
    // owns changes; the only memory touched is the 4 bytes pushed on and popped off the stack.
    #[allow(unsafe_code)]
    unsafe {
        core::arch::asm!(
            "vpush {{s0}}",
            "vmov s0, {x}",
            "vsqrt.f32 s0, s0",
            "vmov {root}, s0",
            "vpop {{s0}}",
            x = in(reg) x.to_bits(),
            root = lateout(reg) root,
            options(pure, nomem, preserves_flags)
        );
    }
    f32::from_bits(root)
}

/// The length of a 2-D vector.
#[inline]
pub(crate) fn norm(v: &Vector2<f32>) -> f32 {
    sqrtf(v.norm_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_correctly_rounded() {
        for x in [0.0f32, 1e-30, 0.5, 2.0, 3.0, 1e10, f32::MAX] {
            assert_eq!(sqrtf(x).to_bits(), sqrtf_reference(x).to_bits(), "{x}");
        }
        assert!(sqrtf(-1.0).is_nan());
        assert_eq!(norm(&Vector2::new(3.0, 4.0)), 5.0);
    }

    #[test]
    fn clamp_gives_the_bits_of_f32_clamp() {
        let values = [
            f32::NEG_INFINITY,
            -270.0,
            -1.5,
            -0.0,
            0.0,
            1e-30,
            0.7,
            135.0,
            270.0,
            f32::INFINITY,
            f32::NAN,
        ];
        for lo in values.iter().copied().filter(|v| !v.is_nan()) {
            for hi in values.iter().copied().filter(|v| *v >= lo) {
                for x in values {
                    assert_eq!(
                        clamp(x, lo, hi).to_bits(),
                        x.clamp(lo, hi).to_bits(),
                        "clamp({x}, {lo}, {hi})"
                    );
                }
            }
        }
        // Where f32::clamp would panic, it answers.
        assert_eq!(clamp(5.0, 1.0, -1.0), -1.0);
        assert_eq!(clamp(0.5, f32::NAN, 1.0), 0.5);
    }

    /// √x rounded once from the exact f64 root (f64 has more than twice f32's precision, so
    /// rounding the f64 result to f32 is the correctly rounded f32 root).
    fn sqrtf_reference(x: f32) -> f32 {
        libm::sqrt(f64::from(x)) as f32
    }
}
