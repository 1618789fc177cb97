/* QEMU mps2-an500 (Cortex-M7): ZBT SSRAM1, 4 MiB at 0x0000_0000 (code, vector table at 0, where
 * QEMU's armv7m_load_kernel puts the ELF and the core fetches SP and Reset at reset), and
 * ZBT SSRAM2&3, 4 MiB at 0x2000_0000 (data). Both are plain RAM in QEMU (hw/arm/mps2.c). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
