/* Linker command file of the C6748 navigation firmware (TI cl6x, EABI). No heap (-heap 0 in the
 * toolchain file): the firmware allocates nothing at run time. The 43-state filter (~50 kB) and the
 * reader/front-end state live in L2; code and constants in L2 too (256 KiB), spill to shared RAM. */
-stack 0x10000
-heap  0x0

MEMORY
{
    L2RAM   o = 0x11800000  l = 0x00040000   /* 256 KiB DSP L2 (global address) */
    SHRAM   o = 0x80000000  l = 0x00020000   /* 128 KiB shared RAM */
    DDR     o = 0xC0000000  l = 0x08000000   /* 128 MiB mDDR/DDR2 */
}

SECTIONS
{
    .vecs       > L2RAM, align = 1024
    .text       > L2RAM | SHRAM
    .const      > L2RAM | SHRAM
    .switch     > L2RAM
    .cinit      > L2RAM | SHRAM
    .init_array > L2RAM
    .bss        > L2RAM
    .far        > L2RAM | SHRAM
    .fardata    > L2RAM
    .neardata   > L2RAM
    .rodata     > L2RAM
    .stack      > L2RAM
    .sysmem     > L2RAM
}
