//! Per-material appearance: which texture an object wears, how it reflects light and how the
//! depth sensor sees it. RGB and depth carry complementary evidence of the material (the premise
//! of the paper's fusion network, §III-B): glass is see-through and drops out, metal and ceramic
//! shine and drop out at highlights, sponge and cloth are rough, cardboard is corrugated.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::config::{MaterialLook, SurfaceLook, SynthConfig};
use crate::textures::{Albedo, Procedural, Tile, find_pattern, parse_pat, srgb_to_linear};
use matmap_data::taxonomy::Material;

/// The tiles found at run time, by pattern stem, and what was looked for.
#[derive(Debug, Default)]
pub struct TextureLibrary {
    tiles: BTreeMap<String, Arc<Tile>>,
    /// Stems found (file stem → path) and missing, for `synth.json`.
    pub found: BTreeMap<String, String>,
    pub missing: Vec<String>,
    /// Unreadable files (path: reason); they are skipped, not fatal.
    pub unreadable: Vec<String>,
}

impl TextureLibrary {
    /// Loads every pattern the config names from `textures.gimp_dir` (nothing when disabled or absent).
    pub fn load(cfg: &SynthConfig) -> TextureLibrary {
        let mut lib = TextureLibrary::default();
        if !cfg.textures.use_gimp {
            return lib;
        }
        let dir = Path::new(&cfg.textures.gimp_dir);
        let mut stems: Vec<&String> =
            cfg.materials.values().flat_map(|m| m.patterns.iter().chain(&m.held_out_patterns)).collect();
        for s in [&cfg.room.floor, &cfg.room.walls, &cfg.room.ceiling] {
            stems.extend(s.patterns.iter());
        }
        stems.sort();
        stems.dedup();
        for stem in stems {
            match find_pattern(dir, stem) {
                None => lib.missing.push(stem.clone()),
                Some(path) => match std::fs::read(&path) {
                    Ok(bytes) => match parse_pat(&bytes, &path) {
                        Ok(tile) => {
                            lib.found.insert(stem.clone(), path.display().to_string());
                            lib.tiles.insert(stem.clone(), Arc::new(tile));
                        }
                        Err(e) => lib.unreadable.push(e.to_string()),
                    },
                    Err(e) => lib.unreadable.push(format!("{}: {e}", path.display())),
                },
            }
        }
        lib
    }

    fn tiles_for(&self, stems: &[String]) -> Vec<Arc<Tile>> {
        stems.iter().filter_map(|s| self.tiles.get(s).cloned()).collect()
    }
}

/// How one object (or structural surface) looks and measures.
#[derive(Debug, Clone)]
pub struct Appearance {
    pub albedo: Albedo,
    /// Procedural family, also used for the depth relief pattern.
    pub kind: Procedural,
    pub specular: f32,
    pub shininess: f32,
    pub relief_m: f64,
    pub relief_period_m: f64,
    pub transmission: f32,
    pub see_through: f32,
    pub dropout: f32,
    pub specular_dropout: f32,
    /// Metals tint their highlights with their own colour.
    pub metallic: bool,
    pub seed: u32,
}

fn colour_lin(c: [u8; 3]) -> [f32; 3] {
    [srgb_to_linear(c[0]), srgb_to_linear(c[1]), srgb_to_linear(c[2])]
}

/// Picks an object's appearance for `material`: a real tile with probability
/// `textures.tile_fraction` when the library has one, else the procedural pattern on a palette colour.
pub fn object_appearance(
    cfg: &SynthConfig,
    lib: &TextureLibrary,
    material: Material,
    rng: &mut ChaCha8Rng,
) -> Appearance {
    let look: &MaterialLook = cfg.look(material);
    let kind = Procedural::parse(&look.procedural).unwrap_or(Procedural::Plastic);
    let base = colour_lin(look.colours[rng.random_range(0..look.colours.len())]);
    let offset = [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0];
    let seed = rng.random::<u32>();
    let tiles = lib.tiles_for(&look.patterns_for(cfg.textures.split));
    let use_tile = !tiles.is_empty() && rng.random::<f64>() < cfg.textures.tile_fraction;
    let albedo = if use_tile {
        let tile = tiles[rng.random_range(0..tiles.len())].clone();
        // Vary brightness a little between instances; re-colour where the material asks for it.
        let g = 0.85 + 0.3 * rng.random::<f32>();
        let tint = if look.tint_tiles { base.map(|c| g * c / tile.mean) } else { [g, g, g] };
        Albedo::Tile { tile, tint, tile_m: look.tile_m, offset }
    } else {
        Albedo::Procedural { kind, colour: base, tile_m: look.tile_m, offset, seed }
    };
    Appearance {
        albedo,
        kind,
        specular: look.specular as f32,
        shininess: look.shininess as f32,
        relief_m: look.relief_m,
        relief_period_m: look.relief_period_m,
        transmission: look.transmission as f32,
        see_through: look.see_through as f32,
        dropout: look.dropout as f32,
        specular_dropout: look.specular_dropout as f32,
        metallic: material == Material::Metal,
        seed,
    }
}

/// Appearance of floor, walls or ceiling.
pub fn surface_appearance(look: &SurfaceLook, lib: &TextureLibrary, rng: &mut ChaCha8Rng) -> Appearance {
    let kind = Procedural::parse(&look.procedural).unwrap_or(Procedural::Plaster);
    let offset = [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0];
    let seed = rng.random::<u32>();
    let tiles = lib.tiles_for(&look.patterns);
    let albedo = if tiles.is_empty() {
        Albedo::Procedural { kind, colour: colour_lin(look.colour), tile_m: look.tile_m, offset, seed }
    } else {
        let tile = tiles[rng.random_range(0..tiles.len())].clone();
        Albedo::Tile { tile, tint: [1.0; 3], tile_m: look.tile_m, offset }
    };
    Appearance {
        albedo,
        kind,
        specular: 0.05,
        shininess: 10.0,
        relief_m: 0.0,
        relief_period_m: 1.0,
        transmission: 0.0,
        see_through: 0.0,
        dropout: 0.0,
        specular_dropout: 0.0,
        metallic: false,
        seed,
    }
}
