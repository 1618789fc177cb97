//! The square root, on the FPU's own instruction where the core runs on a hard-float Arm.
//!
//! `libm::sqrtf` is a software routine on Arm (it uses the hardware only on x86-64 SSE2,
//! AArch64 and wasm), and a `no_std` crate on stable Rust has no other way to reach `VSQRT.F32`.
//! IEEE 754 requires the square root to be correctly rounded, so `VSQRT.F32` on the Cortex-M7
//! and `sqrtss` (through libm) on x86-64 return the same bits: the Cortex-M7 harness checks it.

use nalgebra::Vector2;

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

    /// √x rounded once from the exact f64 root (f64 has more than twice f32's precision, so
    /// rounding the f64 result to f32 is the correctly rounded f32 root).
    fn sqrtf_reference(x: f32) -> f32 {
        libm::sqrt(f64::from(x)) as f32
    }
}
