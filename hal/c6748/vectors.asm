; Interrupt service table of the C6748 port (TI C6000 assembler, EABI). 16 fetch packets of
; 8 instructions, 1 KiB aligned; ISTP is set to rins_vectors by GpioCycleInterrupt::attach().
; Entry 0 is reset (the RTS start-up _c_int00), 4 is CPU INT4 = the 200 Hz GPIO edge.
        .global rins_vectors
        .ref    _c_int00
        .ref    rins_c6748_int4

VEC_ENTRY .macro addr
        STW     B0, *--B15
        MVKL    addr, B0
        MVKH    addr, B0
        B       B0
        LDW     *B15++, B0
        NOP     2
        NOP
        NOP
        .endm

VEC_DUMMY .macro
        B       IRP
        NOP     5
        NOP
        NOP
        NOP
        NOP
        NOP
        NOP
        .endm

        .sect   ".vecs"
        .align  1024
rins_vectors:
        VEC_ENTRY _c_int00        ; 0 reset
        VEC_DUMMY                 ; 1 NMI
        VEC_DUMMY                 ; 2 reserved
        VEC_DUMMY                 ; 3 reserved
        VEC_ENTRY rins_c6748_int4 ; 4 200 Hz cycle edge
        VEC_DUMMY                 ; 5
        VEC_DUMMY                 ; 6
        VEC_DUMMY                 ; 7
        VEC_DUMMY                 ; 8
        VEC_DUMMY                 ; 9
        VEC_DUMMY                 ; 10
        VEC_DUMMY                 ; 11
        VEC_DUMMY                 ; 12
        VEC_DUMMY                 ; 13
        VEC_DUMMY                 ; 14
        VEC_DUMMY                 ; 15
