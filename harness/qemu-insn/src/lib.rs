//! A QEMU TCG plugin (plugin API version 1, as in Debian 12's QEMU 7.2) that counts the guest
//! instructions executed between two marker addresses.
//!
//! `-plugin libqemu_insn.so,begin=0xADDR,end=0xADDR,out=FILE`: every time the translation
//! block starting at `begin` runs, a region opens; the next time the block at `end` runs, the
//! region closes and its instruction count (every instruction of every block executed from the
//! `begin` block, inclusive, to the `end` block, exclusive) is appended to `FILE`, one decimal
//! number a line. Both markers must be function entries (a call always starts a new block, and
//! no block runs through into a function), so block granularity is exact. Counting happens per
//! executed block (QEMU runs a block to its end unless an exception interrupts it; the measured
//! code raises none). Single vCPU only.
//!
//! The declarations below are the few entries of QEMU's `qemu-plugin.h` (API version 1) this
//! plugin uses; QEMU resolves them from its own executable when it loads the plugin.
#![allow(unsafe_code)] // an FFI plugin: every entry point is called by QEMU through C pointers

use std::ffi::{CStr, c_char, c_int, c_uint, c_void};
use std::fs::File;
use std::io::Write;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

type PluginId = u64;

#[repr(C)]
struct QemuPluginTb {
    _opaque: [u8; 0],
}

type TbTransCb = extern "C" fn(id: PluginId, tb: *mut QemuPluginTb);
type VcpuUdataCb = extern "C" fn(vcpu_index: c_uint, userdata: *mut c_void);
type UdataCb = extern "C" fn(id: PluginId, userdata: *mut c_void);

/// `QEMU_PLUGIN_CB_NO_REGS`
const CB_NO_REGS: c_int = 0;

unsafe extern "C" {
    fn qemu_plugin_register_vcpu_tb_trans_cb(id: PluginId, cb: TbTransCb);
    fn qemu_plugin_register_vcpu_tb_exec_cb(
        tb: *mut QemuPluginTb,
        cb: VcpuUdataCb,
        flags: c_int,
        userdata: *mut c_void,
    );
    fn qemu_plugin_register_atexit_cb(id: PluginId, cb: UdataCb, userdata: *mut c_void);
    fn qemu_plugin_tb_n_insns(tb: *const QemuPluginTb) -> usize;
    fn qemu_plugin_tb_vaddr(tb: *const QemuPluginTb) -> u64;
}

/// The plugin API version this plugin was written against.
#[unsafe(no_mangle)]
pub static qemu_plugin_version: c_int = 1;

static BEGIN: AtomicU64 = AtomicU64::new(u64::MAX);
static END: AtomicU64 = AtomicU64::new(u64::MAX);
/// Instructions executed so far (blocks entered, weighted by their length).
static EXECUTED: AtomicU64 = AtomicU64::new(0);
/// `EXECUTED` when the open region began.
static OPENED_AT: AtomicU64 = AtomicU64::new(0);
static OPEN: AtomicBool = AtomicBool::new(false);
static OUT: Mutex<Option<File>> = Mutex::new(None);

const KIND_PLAIN: u64 = 0;
const KIND_BEGIN: u64 = 1;
const KIND_END: u64 = 2;

extern "C" fn on_exec(_vcpu: c_uint, userdata: *mut c_void) {
    let packed = userdata as usize as u64;
    let (kind, n) = (packed & 3, packed >> 2);
    if kind == KIND_BEGIN {
        OPENED_AT.store(EXECUTED.load(Ordering::Relaxed), Ordering::Relaxed);
        OPEN.store(true, Ordering::Relaxed);
    } else if kind == KIND_END && OPEN.swap(false, Ordering::Relaxed) {
        let count = EXECUTED.load(Ordering::Relaxed) - OPENED_AT.load(Ordering::Relaxed);
        if let Ok(mut out) = OUT.lock()
            && let Some(f) = out.as_mut()
        {
            // A failed write shows as a short count file, which run.sh checks.
            let _ = writeln!(f, "{count}");
        }
    }
    EXECUTED.fetch_add(n, Ordering::Relaxed);
}

extern "C" fn on_translate(_id: PluginId, tb: *mut QemuPluginTb) {
    // SAFETY: `tb` is the live handle QEMU passes to this callback.
    let (n, vaddr) = unsafe { (qemu_plugin_tb_n_insns(tb) as u64, qemu_plugin_tb_vaddr(tb)) };
    let kind = if vaddr == BEGIN.load(Ordering::Relaxed) {
        KIND_BEGIN
    } else if vaddr == END.load(Ordering::Relaxed) {
        KIND_END
    } else {
        KIND_PLAIN
    };
    let packed = ((n << 2) | kind) as usize as *mut c_void;
    // SAFETY: registering a callback on the block being translated, as the API requires.
    unsafe { qemu_plugin_register_vcpu_tb_exec_cb(tb, on_exec, CB_NO_REGS, packed) };
}

extern "C" fn on_exit(_id: PluginId, _userdata: *mut c_void) {
    if let Ok(mut out) = OUT.lock()
        && let Some(f) = out.as_mut()
    {
        let _ = f.flush();
    }
}

fn parse_addr(v: &str) -> Option<u64> {
    let v = v.trim();
    match v.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16).ok(),
        None => v.parse().ok(),
    }
}

/// The plugin's entry point: parses `begin=`, `end=` and `out=` and registers the callbacks.
///
/// # Safety
/// Called by QEMU with `argc` valid C strings in `argv`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn qemu_plugin_install(
    id: PluginId,
    _info: *const c_void,
    argc: c_int,
    argv: *const *const c_char,
) -> c_int {
    let mut out_path = None;
    for i in 0..usize::try_from(argc).unwrap_or(0) {
        // SAFETY: QEMU passes `argc` valid, NUL-terminated strings.
        let arg = unsafe { CStr::from_ptr(*argv.add(i)) }.to_string_lossy();
        let Some((key, value)) = arg.split_once('=') else {
            eprintln!("qemu-insn: bad argument {arg:?}");
            return 1;
        };
        match key {
            "begin" | "end" => {
                let Some(addr) = parse_addr(value) else {
                    eprintln!("qemu-insn: bad address {value:?}");
                    return 1;
                };
                // Thumb symbols carry the mode in bit 0; block addresses do not.
                let addr = addr & !1;
                if key == "begin" { &BEGIN } else { &END }.store(addr, Ordering::Relaxed);
            }
            "out" => out_path = Some(value.to_string()),
            _ => {
                eprintln!("qemu-insn: unknown argument {key:?}");
                return 1;
            }
        }
    }
    if BEGIN.load(Ordering::Relaxed) == u64::MAX || END.load(Ordering::Relaxed) == u64::MAX {
        eprintln!("qemu-insn: begin= and end= are required");
        return 1;
    }
    let Some(path) = out_path else {
        eprintln!("qemu-insn: out= is required");
        return 1;
    };
    match File::create(&path) {
        Ok(f) => {
            if let Ok(mut out) = OUT.lock() {
                *out = Some(f);
            }
        }
        Err(e) => {
            eprintln!("qemu-insn: cannot create {path}: {e}");
            return 1;
        }
    }
    // SAFETY: registering callbacks with the id QEMU gave this plugin.
    unsafe {
        qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
        qemu_plugin_register_atexit_cb(id, on_exit, std::ptr::null_mut());
    }
    0
}
