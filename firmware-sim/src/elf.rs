//! The firmware ELF: what to load where, the symbols, and the bytes each region uses.

use std::collections::HashMap;
use std::path::Path;

use object::elf::{FileHeader32, PT_LOAD, SHF_ALLOC, SHT_SYMTAB};
use object::read::elf::{FileHeader, ProgramHeader, SectionHeader, Sym};
use object::LittleEndian;

use crate::abi::{region_of, Region, REGIONS};
use crate::Error;

/// One allocated section.
#[derive(Clone, Debug)]
pub struct Section {
    /// Name.
    pub name: String,
    /// Run-time address.
    pub addr: u64,
    /// Bytes.
    pub size: u64,
    /// The region it runs in.
    pub region: &'static str,
}

/// Bytes one region holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RegionUse {
    /// The region.
    pub region: Region,
    /// Bytes used: run-time sections plus load images placed there.
    pub used: u64,
}

/// A parsed firmware image.
#[derive(Clone, Debug)]
pub struct Firmware {
    /// The file.
    pub bytes: Vec<u8>,
    /// Load images: (physical address, bytes).
    pub loads: Vec<(u64, Vec<u8>)>,
    /// Allocated sections.
    pub sections: Vec<Section>,
    /// Bytes per region, in [`REGIONS`] order.
    pub usage: Vec<RegionUse>,
    symbols: HashMap<String, (u64, u64)>,
    /// Functions: (start, size, demangled name), sorted by start.
    functions: Vec<(u64, u64, String)>,
}

impl Firmware {
    /// Read and check the ELF at `path`.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| {
            let message = format!(
                "cannot read the firmware ELF {}: {e}; build it with firmware-sim/build-firmware.sh",
                path.display()
            );
            Error::caused_by(message, e)
        })?;
        Self::parse(bytes)
    }

    /// Parse an ELF image.
    pub fn parse(bytes: Vec<u8>) -> Result<Self, Error> {
        let data = &bytes[..];
        let hdr = FileHeader32::<LittleEndian>::parse(data).map_err(e("header"))?;
        let endian = hdr.endian().map_err(e("endianness"))?;
        if hdr.e_machine.get(endian) != object::elf::EM_ARM {
            return Err(Error::new("the firmware ELF is not for ARM"));
        }
        let mut loads = Vec::new();
        let mut usage: Vec<RegionUse> = REGIONS
            .iter()
            .map(|&region| RegionUse { region, used: 0 })
            .collect();
        for ph in hdr
            .program_headers(endian, data)
            .map_err(e("program headers"))?
        {
            if ph.p_type(endian) != PT_LOAD || ph.p_filesz(endian) == 0 {
                continue;
            }
            let paddr = u64::from(ph.p_paddr(endian));
            let vaddr = u64::from(ph.p_vaddr(endian));
            let image = ph
                .data(endian, data)
                .map_err(|()| Error::new("ELF segment out of the file"))?
                .to_vec();
            check_inside(paddr, image.len() as u64, "load image")?;
            if paddr != vaddr {
                // A load image copied at start-up (.data): it occupies its load region too.
                let r = region_of(paddr).expect("checked");
                usage
                    .iter_mut()
                    .find(|u| u.region == r)
                    .expect("a region")
                    .used += image.len() as u64;
            }
            loads.push((paddr, image));
        }
        let sections_table = hdr.sections(endian, data).map_err(e("sections"))?;
        let mut sections = Vec::new();
        for s in sections_table.iter() {
            let flags = u64::from(s.sh_flags(endian));
            let size = u64::from(s.sh_size(endian));
            if flags & u64::from(SHF_ALLOC) == 0 || size == 0 {
                continue;
            }
            let name = String::from_utf8_lossy(
                sections_table
                    .section_name(endian, s)
                    .map_err(e("section name"))?,
            )
            .into_owned();
            let addr = u64::from(s.sh_addr(endian));
            let region = check_inside(addr, size, &name)?;
            usage
                .iter_mut()
                .find(|u| u.region == region)
                .expect("a region")
                .used += size;
            sections.push(Section {
                name,
                addr,
                size,
                region: region.name,
            });
        }
        let mut symbols = HashMap::new();
        let mut functions = Vec::new();
        let symtab = sections_table
            .symbols(endian, data, SHT_SYMTAB)
            .map_err(e("symbols"))?;
        for sym in symtab.iter() {
            let Ok(name) = sym.name(endian, symtab.strings()) else {
                continue;
            };
            if name.is_empty() {
                continue;
            }
            let name = String::from_utf8_lossy(name).into_owned();
            if sym.st_type() == object::elf::STT_FUNC && sym.st_size(endian) > 0 {
                functions.push((
                    u64::from(sym.st_value(endian)) & !1,
                    u64::from(sym.st_size(endian)),
                    format!("{:#}", rustc_demangle::demangle(&name)),
                ));
            }
            symbols.insert(
                name,
                (
                    u64::from(sym.st_value(endian)),
                    u64::from(sym.st_size(endian)),
                ),
            );
        }
        functions.sort();
        Ok(Self {
            bytes,
            loads,
            sections,
            usage,
            symbols,
            functions,
        })
    }

    /// Address of a symbol.
    pub fn symbol(&self, name: &str) -> Result<u64, Error> {
        self.symbols
            .get(name)
            .map(|&(a, _)| a)
            .ok_or_else(|| Error::new(format!("the firmware has no symbol `{name}`")))
    }

    /// Size of a symbol, bytes.
    pub fn symbol_size(&self, name: &str) -> Result<u64, Error> {
        self.symbols
            .get(name)
            .map(|&(_, s)| s)
            .ok_or_else(|| Error::new(format!("the firmware has no symbol `{name}`")))
    }

    /// The function holding `addr`.
    pub fn function_at(&self, addr: u64) -> Option<&str> {
        let i = self.functions.partition_point(|f| f.0 <= addr);
        let (start, size, name) = self.functions.get(i.checked_sub(1)?)?;
        (addr < start + size).then_some(name.as_str())
    }

    /// The functions whose demangled name (without its hash) is `path`, or `path` with
    /// generic arguments (`path::<…>`, every monomorphisation): (start, size, name). Empty when
    /// the compiler inlined every call.
    pub fn functions_named(&self, path: &str) -> Vec<(u64, u64, &str)> {
        self.functions
            .iter()
            .filter(|(_, _, n)| {
                n.strip_prefix(path)
                    .is_some_and(|rest| rest.is_empty() || rest.starts_with("::<"))
            })
            .map(|(a, s, n)| (*a, *s, n.as_str()))
            .collect()
    }

    /// Bytes used in a region.
    pub fn used(&self, region: Region) -> u64 {
        self.usage
            .iter()
            .find(|u| u.region == region)
            .map_or(0, |u| u.used)
    }
}

fn e(what: &'static str) -> impl Fn(object::Error) -> Error {
    move |err| Error::caused_by(format!("ELF {what}: {err}"), err)
}

/// The region holding all of `[addr, addr + size)`, or an error naming what sticks out.
fn check_inside(addr: u64, size: u64, what: &str) -> Result<Region, Error> {
    match region_of(addr) {
        Some(r) if addr + size <= r.base + r.size => Ok(r),
        _ => Err(Error::new(format!(
            "{what} at {addr:#010x}..{:#010x} is outside the IWR6843 MSS regions",
            addr + size
        ))),
    }
}
