//! A Cortex-R4F cycle model: each executed A32 instruction costs the cycles of its class, and
//! branches cost what the R4's prediction makes of them.
//!
//! ## The model
//!
//! Source: *Cortex-R4 and Cortex-R4F Technical Reference Manual*, ARM DDI 0363E, chapter 14
//! "Cycle Timings and Interlock Behavior" (TRM below). Where the retrievable pages of the TRM
//! did not give a figure, the figure is taken from the Cortex-R5 TRM (ARM DDI 0460C, appendix B,
//! same ARMv7-R pipeline) or from GCC's Cortex-R4/R4F scheduling models
//! (`gcc/config/arm/cortex-r4.md`, `cortex-r4f.md`, written from the TRM), and is marked so.
//! Every figure marked *assumed* is a modelling choice, not a published number.
//!
//! | class | instructions | cycles | source |
//! |---|---|---|---|
//! | ALU | data processing, moves, shifts, extend/pack/saturate, bit fields, parallel add | 1 | TRM §14.3 ("most data processing instructions are single-cycle") |
//! | multiply/MAC | MUL, MLA, MLS, UMULL, SMULL, UMLAL, SMLAL, SMMUL/SMMLA, SMLALxy | 2 | DDI 0460C Table B.9; GCC `cortex_r4_mul_2` (2 issue cycles) |
//! | multiply/MAC (DSP) | SMULxy, SMLAxy, SMULWy, SMLAWy, SMUAD, SMLAD, SMUSD, SMLSD, SMLALD, USAD8 | 1 | DDI 0460C Table B.9; GCC `cortex_r4_mul` |
//! | divide | SDIV, UDIV | 10 | assumed: GCC's average (data-dependent on the chip) |
//! | load | LDR, LDRB/H/SB/SH, LDRD, LDREX, PLD | 2 | TRM: 1 issue cycle; +1 assumed load-use interlock (result latency 2) |
//! | store | STR, STRB/H, STRD, STREX | 1 | TRM / GCC `cortex_r4_store_1_2` |
//! | load/store multiple | LDM/POP, STM/PUSH of n registers | ⌈n/2⌉ (+1 if a load) | 64-bit TCM port, GCC `load3_4` = 2; +1 load-use assumed |
//! | branch, direct | B, BL, BLX imm | 1 predicted, 8 mispredicted | TRM Table 14-10 |
//! | branch, return | BX LR, POP {…,PC}, LDR PC,\[SP\],#4, MOV PC,LR | 1 predicted by the return stack, 9 not | TRM Table 14-10 |
//! | branch, indirect | BX Rm, BLX Rm, other writes of PC | 9 | TRM Table 14-10 (BLX Rm: 9) |
//! | VFP simple | VMOV, VABS, VNEG, VCMP, VMRS/VMSR, core↔VFP moves | 1 | GCC `cortex_r4_fcpys`/`ffariths` (1 issue) |
//! | VFP arith (f32) | VADD, VSUB, VMUL, VNMUL, VCVT | 2 | GCC latency 3 − 1 (its "base latencies are 1 more than the TRM"): the TRM result latency, assumed always waited for |
//! | VFP MAC (f32) | VMLA, VMLS, VNMLA, VNMLS | 5 | GCC `cortex_r4_fmacs` latency 6 − 1, as above |
//! | VFP divide/sqrt (f32) | VDIV, VSQRT | 16 | GCC `cortex_r4_fdivs` latency 17 − 1 |
//! | VFP f64 | add/mul 9, MAC 19, div/sqrt 96, convert 7 | as listed | GCC `cortex_r4_farith`/`fmacd`/`fdivd`/`f_cvt` latencies − 1 |
//! | VFP load / store | VLDR / VSTR; VLDM, VSTM, VPUSH, VPOP of n words | 2 / 1; ⌈n/2⌉ (+1 if a load) | as the integer loads and stores |
//! | system | MRS, MSR, CPS, MCR/MRC, barriers, WFI, SVC | 1 | assumed (outside the hot loops) |
//!
//! A condition-failed instruction is charged as if it executed (the R4 retires it in one cycle;
//! this over-counts failed multiplies and loads, on the safe side).
//!
//! **Branch prediction** (assumed): a bimodal 2-bit counter per conditional branch, unbounded
//! table, starting weakly taken for backward and weakly not-taken for forward branches (the
//! R4's static fallback); unconditional direct branches are always predicted. Returns use a
//! 4-entry return stack (TRM §14.9: "return stack predictions"), pushed by BL/BLX.
//!
//! **Memory**: TCMA and TCMB are zero-wait-state (TRM chapter 8, tightly coupled memories).
//! L3 sits on the MSS interconnect: every L3 access is charged [`L3_WAIT_STATES`] more
//! (**assumed**; TI does not publish the R4F→L3 latency in our notes).
//!
//! Dual issue (the R4 pairs some instructions) is not modelled, nor are interlocks beyond
//! the ones above: the model is meant to err towards more cycles.

/// Extra cycles per access to L3 (assumed).
pub const L3_WAIT_STATES: u64 = 2;

/// Instruction classes, as reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    /// Data processing.
    Alu,
    /// Multiply and multiply-accumulate.
    Mul,
    /// Hardware divide.
    Div,
    /// Loads (single and multiple).
    Load,
    /// Stores (single and multiple).
    Store,
    /// Branches.
    Branch,
    /// VFP data processing and moves.
    Vfp,
    /// VFP loads and stores.
    VfpMem,
    /// System instructions.
    System,
    /// Thumb code (not modelled: 1 cycle each).
    Thumb,
}

impl Class {
    /// Every class, in report order.
    pub const ALL: [Class; 10] = [
        Class::Alu,
        Class::Mul,
        Class::Div,
        Class::Load,
        Class::Store,
        Class::Branch,
        Class::Vfp,
        Class::VfpMem,
        Class::System,
        Class::Thumb,
    ];
    /// Index in [`Class::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Class::Alu => "ALU",
            Class::Mul => "multiply/MAC",
            Class::Div => "divide",
            Class::Load => "load",
            Class::Store => "store",
            Class::Branch => "branch",
            Class::Vfp => "VFP",
            Class::VfpMem => "VFP load/store",
            Class::System => "system",
            Class::Thumb => "Thumb (unmodelled)",
        }
    }
}

/// How an instruction changes the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Falls through.
    None,
    /// Direct branch to `target`; `link` for BL/BLX.
    Direct {
        /// Conditional.
        cond: bool,
        /// Saves a return address.
        link: bool,
        /// Target.
        target: u64,
    },
    /// A return (predicted by the return stack).
    Return {
        /// Conditional.
        cond: bool,
    },
    /// Any other write of the PC.
    Indirect {
        /// Conditional.
        cond: bool,
        /// Saves a return address.
        link: bool,
    },
}

/// One decoded instruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decoded {
    /// Its class.
    pub class: Class,
    /// Cycles, branches excepted (their cost depends on prediction).
    pub cycles: u32,
    /// Its effect on the flow.
    pub flow: Flow,
}

const fn d(class: Class, cycles: u32) -> Decoded {
    Decoded {
        class,
        cycles,
        flow: Flow::None,
    }
}

fn bits(w: u32, hi: u32, lo: u32) -> u32 {
    (w >> lo) & ((1 << (hi - lo + 1)) - 1)
}

fn load_multiple_cycles(n: u32, load: bool) -> u32 {
    n.div_ceil(2).max(1) + load as u32
}

/// Decode the A32 instruction `w` at `pc` into its class and cost.
pub fn decode_a32(w: u32, pc: u64) -> Decoded {
    let cond = bits(w, 31, 28);
    let conditional = cond != 0b1110;
    if cond == 0b1111 {
        return decode_unconditional(w, pc);
    }
    let rd = bits(w, 15, 12);
    match bits(w, 27, 25) {
        0b000 => {
            let op = bits(w, 7, 4);
            if op == 0b1001 {
                if bits(w, 24, 24) == 0 {
                    return d(Class::Mul, 2);
                }
                // SWP, LDREX/STREX.
                return if bits(w, 20, 20) == 1 {
                    d(Class::Load, 2)
                } else {
                    d(Class::Store, 1)
                };
            }
            if bits(w, 7, 7) == 1 && bits(w, 4, 4) == 1 {
                // Extra loads/stores: LDRH/STRH/LDRSB/LDRSH/LDRD/STRD.
                let load = bits(w, 20, 20) == 1 || bits(w, 6, 5) == 0b10;
                if load && bits(w, 6, 5) != 0b10 && rd == 15 {
                    return writes_pc(Class::Load, 2, conditional, false);
                }
                return if load {
                    d(Class::Load, 2)
                } else {
                    d(Class::Store, 1)
                };
            }
            if bits(w, 24, 23) == 0b10 && bits(w, 20, 20) == 0 {
                if bits(w, 7, 7) == 1 {
                    // Halfword multiplies: SMLALxy takes 2, the others 1.
                    return d(Class::Mul, if bits(w, 22, 21) == 0b10 { 2 } else { 1 });
                }
                // Miscellaneous: BX, BLX (register), CLZ, MRS/MSR, saturating add/sub.
                return match (bits(w, 22, 21), op) {
                    (0b01, 0b0001) if bits(w, 3, 0) == 14 => Decoded {
                        class: Class::Branch,
                        cycles: 0,
                        flow: Flow::Return { cond: conditional },
                    },
                    (0b01, 0b0001) => Decoded {
                        class: Class::Branch,
                        cycles: 0,
                        flow: Flow::Indirect {
                            cond: conditional,
                            link: false,
                        },
                    },
                    (0b01, 0b0011) => Decoded {
                        class: Class::Branch,
                        cycles: 0,
                        flow: Flow::Indirect {
                            cond: conditional,
                            link: true,
                        },
                    },
                    (_, 0b0000) | (_, 0b0111) => d(Class::System, 1),
                    _ => d(Class::Alu, 1),
                };
            }
            data_processing(w, conditional)
        }
        0b001 => {
            if bits(w, 24, 23) == 0b10 && bits(w, 20, 20) == 0 {
                // MOVW/MOVT (ALU), MSR immediate and hints (system).
                return if bits(w, 21, 21) == 0 {
                    d(Class::Alu, 1)
                } else {
                    d(Class::System, 1)
                };
            }
            data_processing(w, conditional)
        }
        0b010 => single_load_store(w, conditional),
        0b011 => {
            if bits(w, 4, 4) == 0 {
                return single_load_store(w, conditional);
            }
            media(w)
        }
        0b100 => {
            let n = (w & 0xffff).count_ones();
            let load = bits(w, 20, 20) == 1;
            let cycles = load_multiple_cycles(n, load);
            if load && bits(w, 15, 15) == 1 {
                let ret = bits(w, 19, 16) == 13;
                return Decoded {
                    class: Class::Load,
                    cycles,
                    flow: if ret {
                        Flow::Return { cond: conditional }
                    } else {
                        Flow::Indirect {
                            cond: conditional,
                            link: false,
                        }
                    },
                };
            }
            d(if load { Class::Load } else { Class::Store }, cycles)
        }
        0b101 => {
            let imm = ((w & 0x00ff_ffff) << 8) as i32 >> 6;
            Decoded {
                class: Class::Branch,
                cycles: 0,
                flow: Flow::Direct {
                    cond: conditional,
                    link: bits(w, 24, 24) == 1,
                    target: (pc as i64 + 8 + imm as i64) as u64 & 0xffff_ffff,
                },
            }
        }
        0b110 => coprocessor_memory(w),
        _ => {
            if bits(w, 24, 24) == 1 {
                return d(Class::System, 1); // SVC
            }
            coprocessor_data(w)
        }
    }
}

fn writes_pc(class: Class, cycles: u32, cond: bool, link: bool) -> Decoded {
    Decoded {
        class,
        cycles,
        flow: Flow::Indirect { cond, link },
    }
}

fn data_processing(w: u32, conditional: bool) -> Decoded {
    let opcode = bits(w, 24, 21);
    let is_test = (0b1000..=0b1011).contains(&opcode);
    if bits(w, 15, 12) == 15 && !is_test {
        // MOV PC, LR is a return; any other write of the PC an indirect branch.
        let mov_lr = opcode == 0b1101 && bits(w, 25, 25) == 0 && bits(w, 11, 0) == 14;
        return Decoded {
            class: Class::Branch,
            cycles: 0,
            flow: if mov_lr {
                Flow::Return { cond: conditional }
            } else {
                Flow::Indirect {
                    cond: conditional,
                    link: false,
                }
            },
        };
    }
    d(Class::Alu, 1)
}

fn single_load_store(w: u32, conditional: bool) -> Decoded {
    let load = bits(w, 20, 20) == 1;
    if !load {
        return d(Class::Store, 1);
    }
    if bits(w, 15, 12) == 15 {
        // LDR PC, [SP], #4 is a return (POP {PC}); other loads of the PC are indirect.
        let pop = bits(w, 19, 16) == 13 && bits(w, 24, 23) == 0b01 && bits(w, 25, 25) == 0;
        return Decoded {
            class: Class::Load,
            cycles: 2,
            flow: if pop {
                Flow::Return { cond: conditional }
            } else {
                Flow::Indirect {
                    cond: conditional,
                    link: false,
                }
            },
        };
    }
    d(Class::Load, 2)
}

fn media(w: u32) -> Decoded {
    let op1 = bits(w, 24, 20);
    match op1 >> 3 {
        0b00 | 0b01 => d(Class::Alu, 1), // parallel add/sub, pack, extend, saturate, reverse
        0b10 => match bits(w, 22, 20) {
            0b000 => d(Class::Mul, 1),          // SMLAD, SMUAD, SMLSD, SMUSD
            0b001 | 0b011 => d(Class::Div, 10), // SDIV, UDIV
            0b100 => d(Class::Mul, 1),          // SMLALD, SMLSLD
            0b101 => d(Class::Mul, 2),          // SMMUL, SMMLA, SMMLS
            _ => d(Class::Alu, 1),
        },
        _ => {
            if op1 == 0b11000 && bits(w, 7, 5) == 0 {
                d(Class::Mul, 1) // USAD8, USADA8
            } else if op1 == 0b11111 && bits(w, 7, 5) == 0b111 {
                d(Class::System, 1) // UDF
            } else {
                d(Class::Alu, 1) // SBFX, UBFX, BFI, BFC
            }
        }
    }
}

fn coprocessor_memory(w: u32) -> Decoded {
    let cp = bits(w, 11, 8);
    if cp != 0b1010 && cp != 0b1011 {
        return d(Class::System, 1);
    }
    let load = bits(w, 20, 20) == 1;
    let (p, wb) = (bits(w, 24, 24), bits(w, 21, 21));
    if bits(w, 24, 21) == 0b0010 {
        // VMOV between two core registers and a double or two singles.
        return d(Class::Vfp, 1);
    }
    if p == 1 && wb == 0 {
        // VLDR / VSTR.
        return if load {
            d(Class::VfpMem, 2)
        } else {
            d(Class::VfpMem, 1)
        };
    }
    let words = bits(w, 7, 0);
    d(Class::VfpMem, load_multiple_cycles(words, load))
}

fn coprocessor_data(w: u32) -> Decoded {
    let cp = bits(w, 11, 8);
    if cp != 0b1010 && cp != 0b1011 {
        return d(Class::System, 1); // MCR/MRC/CDP to CP15 and others
    }
    if bits(w, 4, 4) == 1 {
        return d(Class::Vfp, 1); // VMOV core <-> single, VMRS, VMSR
    }
    let double = cp == 0b1011;
    let key = (bits(w, 23, 23) << 2) | bits(w, 21, 20);
    let (f32c, f64c) = match key {
        0b000 | 0b001 | 0b101 | 0b110 => (5, 19), // VMLA, VMLS, VNMLA, VNMLS, VFMA family
        0b010 | 0b011 => (2, 9),                  // VMUL, VNMUL, VADD, VSUB
        0b100 => (16, 96),                        // VDIV
        _ => {
            let (opc2, opc3) = (bits(w, 19, 16), bits(w, 7, 6));
            if opc3 & 1 == 0 {
                (1, 1) // VMOV immediate
            } else {
                match opc2 {
                    0b0001 if opc3 == 0b11 => (16, 96),          // VSQRT
                    0b0000 | 0b0001 | 0b0100 | 0b0101 => (1, 1), // VMOV, VABS, VNEG, VCMP
                    _ => (2, 7),                                 // VCVT (all kinds)
                }
            }
        }
    };
    d(Class::Vfp, if double { f64c } else { f32c })
}

fn decode_unconditional(w: u32, pc: u64) -> Decoded {
    match bits(w, 27, 25) {
        0b101 => {
            // BLX immediate (to Thumb).
            let imm = (((w & 0x00ff_ffff) << 8) as i32 >> 6) | ((bits(w, 24, 24) as i32) << 1);
            Decoded {
                class: Class::Branch,
                cycles: 0,
                flow: Flow::Direct {
                    cond: false,
                    link: true,
                    target: (pc as i64 + 8 + imm as i64) as u64 & 0xffff_ffff,
                },
            }
        }
        0b010 | 0b011 if bits(w, 24, 20) & 0b10001 == 0b10001 => d(Class::Load, 1), // PLD, PLI
        _ => d(Class::System, 1), // CPS, SETEND, barriers, CLREX, SRS, RFE
    }
}

/// Cycles of a branch that was or was not taken, given the prediction.
pub const BRANCH_PREDICTED: u64 = 1;
/// Cycles of a mispredicted direct branch (TRM Table 14-10).
pub const BRANCH_MISPREDICTED: u64 = 8;
/// Cycles of a return the return stack mispredicted, and of indirect branches (Table 14-10).
pub const BRANCH_INDIRECT: u64 = 9;
/// Return stack depth.
pub const RETURN_STACK_DEPTH: usize = 4;

/// One translated block's static cost.
#[derive(Clone, Debug)]
pub struct BlockCost {
    /// Instructions.
    pub insns: u32,
    /// Cycles of everything but the final branch.
    pub cycles: u64,
    /// Instructions and cycles per class.
    pub by_class: [(u32, u32); Class::ALL.len()],
    /// The final instruction's flow, with its address.
    pub terminator: Option<(u64, Flow)>,
}

impl BlockCost {
    /// Decode the A32 block at `addr` from its bytes.
    pub fn a32(addr: u64, code: &[u8]) -> Self {
        let mut b = BlockCost {
            insns: 0,
            cycles: 0,
            by_class: [(0, 0); Class::ALL.len()],
            terminator: None,
        };
        for (i, c) in code.chunks_exact(4).enumerate() {
            let pc = addr + 4 * i as u64;
            let x = decode_a32(u32::from_le_bytes([c[0], c[1], c[2], c[3]]), pc);
            b.insns += 1;
            b.cycles += u64::from(x.cycles);
            let k = &mut b.by_class[x.class.index()];
            k.0 += 1;
            k.1 += x.cycles;
            b.terminator = (x.flow != Flow::None).then_some((pc, x.flow));
        }
        b
    }
    /// A Thumb block: not modelled, one cycle per 2 bytes.
    pub fn thumb(code_len: usize) -> Self {
        let n = (code_len / 2) as u32;
        let mut by_class = [(0, 0); Class::ALL.len()];
        by_class[Class::Thumb.index()] = (n, n);
        BlockCost {
            insns: n,
            cycles: u64::from(n),
            by_class,
            terminator: None,
        }
    }
}

/// Totals of a run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Instructions executed.
    pub instructions: u64,
    /// Modelled cycles.
    pub cycles: u64,
    /// Instructions per class.
    pub class_insns: [u64; Class::ALL.len()],
    /// Cycles per class (branches include their prediction cost).
    pub class_cycles: [u64; Class::ALL.len()],
    /// Branches mispredicted (direct, return) and indirect branches.
    pub mispredicts: u64,
    /// Accesses to L3.
    pub l3_accesses: u64,
}

impl Counts {
    /// Cycles including the L3 wait states.
    pub fn total_cycles(&self) -> u64 {
        self.cycles + self.l3_accesses * L3_WAIT_STATES
    }
    /// `self - earlier`.
    pub fn since(&self, earlier: &Counts) -> Counts {
        let mut c = Counts {
            instructions: self.instructions - earlier.instructions,
            cycles: self.cycles - earlier.cycles,
            mispredicts: self.mispredicts - earlier.mispredicts,
            l3_accesses: self.l3_accesses - earlier.l3_accesses,
            ..Counts::default()
        };
        for i in 0..Class::ALL.len() {
            c.class_insns[i] = self.class_insns[i] - earlier.class_insns[i];
            c.class_cycles[i] = self.class_cycles[i] - earlier.class_cycles[i];
        }
        c
    }
}

/// The dynamic part of the model: prediction state and running totals.
#[derive(Debug, Default)]
pub struct Tracker {
    /// Totals so far.
    pub counts: Counts,
    cache: std::collections::HashMap<(u64, u32), std::rc::Rc<BlockCost>>,
    counters: std::collections::HashMap<u64, u8>,
    return_stack: Vec<u64>,
    pending: Option<(u64, Flow)>,
    profile: Option<std::collections::HashMap<u64, (u64, u64)>>,
}

impl Tracker {
    /// A cached block.
    pub fn cached(&self, addr: u64, size: u32) -> Option<std::rc::Rc<BlockCost>> {
        self.cache.get(&(addr, size)).cloned()
    }
    /// Cache a block.
    pub fn insert(&mut self, addr: u64, size: u32, b: BlockCost) -> std::rc::Rc<BlockCost> {
        let b = std::rc::Rc::new(b);
        self.cache.insert((addr, size), b.clone());
        b
    }
    /// A block starts executing at `addr`.
    pub fn enter(&mut self, addr: u64, b: &BlockCost) {
        self.resolve(addr);
        let c = &mut self.counts;
        c.instructions += u64::from(b.insns);
        c.cycles += b.cycles;
        for (i, &(n, cy)) in b.by_class.iter().enumerate() {
            c.class_insns[i] += u64::from(n);
            c.class_cycles[i] += u64::from(cy);
        }
        self.pending = b.terminator;
        if let Some(p) = &mut self.profile {
            let e = p.entry(addr).or_default();
            e.0 += u64::from(b.insns);
            e.1 += b.cycles;
        }
    }
    /// Start counting instructions and cycles per block (branch costs excepted).
    pub fn enable_profile(&mut self) {
        self.profile = Some(Default::default());
    }
    /// The per-block counts since [`Tracker::enable_profile`]: block address → (instructions,
    /// cycles).
    pub fn take_profile(&mut self) -> std::collections::HashMap<u64, (u64, u64)> {
        self.profile.take().unwrap_or_default()
    }
    /// Execution continues at `next` after the last block: charge its final branch.
    pub fn resolve(&mut self, next: u64) {
        let Some((pc, flow)) = self.pending.take() else {
            return;
        };
        let taken = next != pc + 4;
        let cost = match flow {
            Flow::None => 0,
            Flow::Direct { cond, link, target } => {
                if link && taken {
                    self.push_return(pc + 4);
                }
                if !cond {
                    BRANCH_PREDICTED
                } else {
                    let backward = target <= pc;
                    let ctr = self
                        .counters
                        .entry(pc)
                        .or_insert(if backward { 2 } else { 1 });
                    let predicted_taken = *ctr >= 2;
                    *ctr = if taken {
                        (*ctr + 1).min(3)
                    } else {
                        ctr.saturating_sub(1)
                    };
                    if predicted_taken == taken {
                        BRANCH_PREDICTED
                    } else {
                        self.counts.mispredicts += 1;
                        BRANCH_MISPREDICTED
                    }
                }
            }
            Flow::Return { cond } => {
                if (cond && !taken) || self.return_stack.pop() == Some(next) {
                    BRANCH_PREDICTED
                } else {
                    self.counts.mispredicts += 1;
                    BRANCH_INDIRECT
                }
            }
            Flow::Indirect { cond, link } => {
                if cond && !taken {
                    BRANCH_PREDICTED
                } else {
                    if link {
                        self.push_return(pc + 4);
                    }
                    self.counts.mispredicts += 1;
                    BRANCH_INDIRECT
                }
            }
        };
        self.counts.cycles += cost;
        self.counts.class_cycles[Class::Branch.index()] += cost;
    }
    /// Forget pending flow and the return stack (the host calls an entry anew).
    pub fn restart(&mut self) {
        self.pending = None;
        self.return_stack.clear();
    }
    fn push_return(&mut self, addr: u64) {
        if self.return_stack.len() == RETURN_STACK_DEPTH {
            self.return_stack.remove(0);
        }
        self.return_stack.push(addr);
    }
}
