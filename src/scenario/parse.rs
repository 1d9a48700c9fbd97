//! The TOML walker: typed reads that name the dotted key on every error, and
//! refuse unknown keys (a typo must never fall back to a default).

use super::preset;
use super::*;
use toml::{Table, Value};

/// A view of one TOML table at a dotted path.
struct Node<'a> {
    file: &'a str,
    path: String,
    table: &'a Table,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

impl<'a> Node<'a> {
    /// Opens `table` at `path`, refusing keys not in `allowed`.
    fn open(file: &'a str, path: String, table: &'a Table, allowed: &[&str]) -> Result<Self, InputError> {
        let node = Node { file, path, table };
        for k in table.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(node.err(k, format!("unknown key (expected one of: {})", allowed.join(", "))));
            }
        }
        Ok(node)
    }

    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{}", self.path, k)
        }
    }

    fn err(&self, k: &str, msg: impl Into<String>) -> InputError {
        InputError::new(self.file, self.key(k), msg)
    }

    fn has(&self, k: &str) -> bool {
        self.table.contains_key(k)
    }

    fn num_value(&self, k: &str, v: &Value) -> Result<f64, InputError> {
        let x = match v {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            other => return Err(self.err(k, format!("expected a number, got {}", type_name(other)))),
        };
        if !x.is_finite() {
            return Err(self.err(k, format!("must be a finite number, got {x}")));
        }
        // No quantity of a bridge or a truck in SI units comes near 1e20 (a
        // stiff girder's EI is ~1e12 N·m²); beyond it products overflow.
        if x.abs() > MAX_MAGNITUDE {
            return Err(
                self.err(k, format!("{x:e} is beyond any physical value here (|x| ≤ {MAX_MAGNITUDE:e} in SI units)"))
            );
        }
        Ok(x)
    }

    fn f64(&self, k: &str) -> Result<Option<f64>, InputError> {
        self.table.get(k).map(|v| self.num_value(k, v)).transpose()
    }

    fn f64_req(&self, k: &str) -> Result<f64, InputError> {
        self.f64(k)?.ok_or_else(|| self.err(k, "required key is missing"))
    }

    fn str(&self, k: &str) -> Result<Option<&'a str>, InputError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(other) => Err(self.err(k, format!("expected a string, got {}", type_name(other)))),
        }
    }

    /// A whole number (a count or a 1-based index): every key read here is
    /// in [`INTEGER_KEYS`].
    fn uint(&self, k: &str) -> Result<Option<usize>, InputError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::Integer(i)) if *i >= 0 => Ok(Some(*i as usize)),
            Some(Value::Integer(i)) => Err(self.err(k, format!("must be a non-negative integer, got {i}"))),
            Some(Value::Float(x)) if x.fract() == 0.0 && *x >= 0.0 && *x < 1e9 => Ok(Some(*x as usize)),
            Some(other) => Err(self.err(k, format!("expected an integer, got {}", type_name(other)))),
        }
    }

    fn child(&self, k: &str, allowed: &[&str]) -> Result<Option<Node<'a>>, InputError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(Node::open(self.file, self.key(k), t, allowed)?)),
            Some(other) => Err(self.err(k, format!("expected a table, got {}", type_name(other)))),
        }
    }

    /// A number or an array of numbers.
    fn f64_list(&self, k: &str) -> Result<Option<Vec<f64>>, InputError> {
        match self.table.get(k) {
            None => Ok(None),
            Some(Value::Array(a)) => {
                let mut out = Vec::with_capacity(a.len());
                for (j, v) in a.iter().enumerate() {
                    out.push(self.num_value(&format!("{k}[{j}]"), v)?);
                }
                Ok(Some(out))
            }
            Some(v) => Ok(Some(vec![self.num_value(k, v)?])),
        }
    }

    fn positive(&self, k: &str, x: f64) -> Result<f64, InputError> {
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(k, format!("must be > 0, got {x}")))
        }
    }

    fn non_negative(&self, k: &str, x: f64) -> Result<f64, InputError> {
        if x >= 0.0 {
            Ok(x)
        } else {
            Err(self.err(k, format!("must be >= 0, got {x}")))
        }
    }

    fn pos_req(&self, k: &str) -> Result<f64, InputError> {
        let x = self.f64_req(k)?;
        self.positive(k, x)
    }

    fn pos_opt(&self, k: &str) -> Result<Option<f64>, InputError> {
        self.f64(k)?.map(|x| self.positive(k, x)).transpose()
    }

    fn ratio(&self, k: &str, x: f64) -> Result<f64, InputError> {
        if (0.0..1.0).contains(&x) {
            Ok(x)
        } else {
            Err(self.err(k, format!("damping ratio must be in [0, 1), got {x}")))
        }
    }
}

/// The scenario keys that are whole numbers (read by `Node::uint`): the
/// number of modes or harmonics, the number of girders, the studied girder
/// (1-based). Swept, they are unsigned-integer columns of the outputs.
pub const INTEGER_KEYS: &[&str] = &["bridge.modes", "deck.girders", "deck.girder"];

const TOP: &[&str] = &["bridge", "deck", "vehicle", "bump", "solver", "output"];
const BRIDGE: &[&str] = &[
    "span",
    "EI",
    "mass_per_length",
    "damping_ratio",
    "rayleigh",
    "modes",
    "y_bottom",
    "design_moment",
    "E",
    "I",
    "area",
    "density",
    "dead_load_moment",
    "superimposed_dead_load",
    "max_frequency_hz",
    "residual_flexibility",
];
/// Which deck models read a `[deck]` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Readers {
    /// Any method that reads it (each method refuses the ones it does not).
    Any,
    /// Only the space model (`method = "harmonic"`).
    Harmonic,
}

/// The keys of `[deck]`, in the order error messages list them, each with
/// the deck models that read it.
const DECK: &[(&str, Readers)] = &[
    ("method", Readers::Any),
    ("girders", Readers::Any),
    ("spacing", Readers::Any),
    ("positions", Readers::Any),
    ("girder", Readers::Any),
    ("eta", Readers::Any),
    ("I", Readers::Any),
    ("IT", Readers::Any),
    ("G", Readers::Any),
    ("poisson", Readers::Any),
    ("E", Readers::Any),
    ("slab_width", Readers::Any),
    ("gamma", Readers::Any),
    ("overhang", Readers::Any),
    ("connection", Readers::Harmonic),
    ("slab_thickness", Readers::Harmonic),
    ("transverse_D", Readers::Harmonic),
    ("polar_mass", Readers::Harmonic),
    ("mass_per_length", Readers::Harmonic),
    ("y_bottom", Readers::Harmonic),
    ("design_moment", Readers::Harmonic),
];

/// Every key of `[deck]`.
fn deck_keys() -> Vec<&'static str> {
    DECK.iter().map(|(k, _)| *k).collect()
}

/// Keys of `[deck]` only the space model reads.
fn deck_harmonic_only() -> impl Iterator<Item = &'static str> {
    DECK.iter().filter(|(_, r)| *r == Readers::Harmonic).map(|(k, _)| *k)
}

const VEHICLE: &[&str] =
    &["preset", "body_mass", "pitch_inertia", "track", "axles", "roll_inertia", "suspension_track"];
const AXLE: &[&str] = &[
    "offset",
    "load",
    "position",
    "mass",
    "suspension_stiffness",
    "suspension_damping",
    "tire_stiffness",
    "tire_damping",
    "roll_inertia",
];
const BUMP: &[&str] = &["height", "axles", "x", "lateral", "facing", "sides", "release", "speed", "tire_radius"];
const SOLVER: &[&str] = &["method", "dt", "output_dt", "t_end", "contact", "moment", "gravity"];
const OUTPUT: &[&str] = &["x", "accel_cutoff_hz"];

/// Every key a scenario file accepts, as dotted paths (`bridge.span`,
/// `bridge.rayleigh.f1`, `vehicle.axles.load` for the entries of
/// `[[vehicle.axles]]`): what the user documentation must cover.
pub fn accepted_keys() -> Vec<String> {
    let mut out = Vec::new();
    for (table, keys) in [
        ("bridge", BRIDGE),
        ("deck", &deck_keys()),
        ("vehicle", VEHICLE),
        ("bump", BUMP),
        ("solver", SOLVER),
        ("output", OUTPUT),
    ] {
        out.extend(keys.iter().map(|k| format!("{table}.{k}")));
    }
    out.extend(["f1", "f2", "xi1", "xi2"].iter().map(|k| format!("bridge.rayleigh.{k}")));
    out.extend(AXLE.iter().map(|k| format!("vehicle.axles.{k}")));
    out
}

/// Largest magnitude of any number in a scenario file.
pub const MAX_MAGNITUDE: f64 = 1e20;

/// Largest distance of an axle from the body's CG, m.
pub const MAX_AXLE_OFFSET: f64 = 100.0;

/// Most girders (or slab strips) of a deck: far beyond any bridge's, and
/// small enough that the per-girder tables stay tiny.
pub const MAX_GIRDERS: usize = 200;

/// Largest mode count accepted (beyond it the modal sums say nothing more).
pub const MAX_MODES: usize = 400;

/// Most deck modes of the space model (harmonics × modes per harmonic): a
/// coupled system beyond it takes minutes to diagonalise.
pub const MAX_DECK_MODES: usize = 400;

pub(super) fn scenario(table: &Table, file: &str, ignore: &[&str]) -> Result<Scenario, InputError> {
    let mut allowed: Vec<&str> = TOP.to_vec();
    allowed.extend_from_slice(ignore);
    let top = Node::open(file, String::new(), table, &allowed)?;
    let req = |k: &str, allowed: &[&str]| -> Result<Node, InputError> {
        top.child(k, allowed)?.ok_or_else(|| top.err(k, "required table is missing"))
    };
    let empty = Table::new();
    let opt = |k: &str, allowed: &[&str]| -> Result<Node, InputError> {
        Ok(top.child(k, allowed)?.unwrap_or(Node { file, path: k.to_string(), table: &empty }))
    };

    let bridge_node = req("bridge", BRIDGE)?;
    let bridge = bridge(&bridge_node)?;
    let deck_node = req("deck", &deck_keys())?;
    let vehicle_node = req("vehicle", VEHICLE)?;
    let bump_node = req("bump", BUMP)?;
    let solver = solver(&opt("solver", SOLVER)?)?;
    let output_node = opt("output", OUTPUT)?;

    let (deck, bridge_model) = deck(&deck_node, &bridge)?;
    // The deck of every member carries the 3-D truck, the single girder the half-car.
    let vehicle_model = match bridge_model {
        BridgeSpec::Deck(_) => VehicleSpec::FullCar,
        BridgeSpec::Girder(_) => VehicleSpec::HalfCar,
    };
    let space = vehicle_model == VehicleSpec::FullCar;
    if !space {
        refuse_space_only(&bridge_node, &vehicle_node, &bump_node)?;
    }
    let needs_track = !matches!(bridge_model, BridgeSpec::Girder(DistributionMethod::Given(_)));
    let vehicle = vehicle(&vehicle_node, needs_track, space)?;
    let bump = bump(&bump_node, &bridge, &vehicle)?;
    let output = output(&output_node, &bridge)?;

    let sc = Scenario { bridge, deck, bridge_model, vehicle_model, vehicle, bump, solver, output };
    check_axles_on_deck(&sc, &bump_node)?;
    check_lateral(&sc, &bump_node)?;
    Ok(sc)
}

/// Refuses the keys only the space model reads, which the single girder
/// and the half-car would silently ignore.
fn refuse_space_only(bridge: &Node, vehicle: &Node, bump: &Node) -> Result<(), InputError> {
    for (node, keys) in [
        (bridge, &["max_frequency_hz", "residual_flexibility"][..]),
        (vehicle, &["roll_inertia", "suspension_track"][..]),
        (bump, &["sides"][..]),
    ] {
        for k in keys {
            if node.has(k) {
                return Err(node.err(k, "only used with deck.method = \"harmonic\" (the space model)"));
            }
        }
    }
    if let Some(Value::Array(list)) = vehicle.table.get("axles") {
        for (j, v) in list.iter().enumerate() {
            if v.as_table().is_some_and(|t| t.contains_key("roll_inertia")) {
                let key = format!("axles[{}].roll_inertia", j + 1);
                return Err(vehicle.err(&key, "only used with deck.method = \"harmonic\" (the space model)"));
            }
        }
    }
    Ok(())
}

fn bridge(n: &Node) -> Result<Bridge, InputError> {
    let span = n.pos_req("span")?;
    let e = n.pos_opt("E")?;
    let i = n.pos_opt("I")?;
    let ei = match (n.pos_opt("EI")?, e, i) {
        (Some(ei), Some(e), Some(i)) if ((e * i - ei) / ei).abs() > 1e-9 => {
            return Err(n.err("EI", format!("{ei} contradicts E × I = {}", e * i)))
        }
        (Some(ei), _, _) => ei,
        (None, Some(e), Some(i)) => e * i,
        (None, _, _) => return Err(n.err("EI", "required key is missing (or give both E and I)")),
    };
    let area = n.pos_opt("area")?;
    let density = n.pos_opt("density")?;
    let mass_per_length = match (n.pos_opt("mass_per_length")?, area, density) {
        (Some(m), Some(a), Some(r)) if ((a * r - m) / m).abs() > 1e-9 => {
            return Err(n.err("mass_per_length", format!("{m} contradicts area × density = {}", a * r)))
        }
        (Some(m), _, _) => m,
        (None, Some(a), Some(r)) => a * r,
        (None, _, _) => return Err(n.err("mass_per_length", "required key is missing (or give both area and density)")),
    };
    let damping = damping(n)?;
    let modes = n.uint("modes")?.unwrap_or(10);
    if modes == 0 || modes > MAX_MODES {
        return Err(n.err("modes", format!("must be between 1 and {MAX_MODES}, got {modes}")));
    }
    Ok(Bridge {
        span,
        ei,
        mass_per_length,
        damping,
        modes,
        y_bottom: n.pos_opt("y_bottom")?,
        design_moment: n.pos_opt("design_moment")?,
        e,
        i,
        dead_load_moment: dead_load_moment(n)?,
        superimposed_dead_load: n
            .non_negative("superimposed_dead_load", n.f64("superimposed_dead_load")?.unwrap_or(0.0))?,
        max_frequency_hz: n.pos_opt("max_frequency_hz")?,
        residual_flexibility: residual_flexibility(n)?,
    })
}

/// `bridge.damping_ratio`, or the two points of `[bridge.rayleigh]`.
fn damping(n: &Node) -> Result<Damping, InputError> {
    Ok(match (n.f64("damping_ratio")?, n.child("rayleigh", &["f1", "f2", "xi1", "xi2"])?) {
        (Some(_), Some(_)) => return Err(n.err("rayleigh", "give either damping_ratio or [bridge.rayleigh], not both")),
        (Some(xi), None) => Damping::Constant(n.ratio("damping_ratio", xi)?),
        (None, Some(r)) => {
            let f1 = r.pos_req("f1")?;
            let f2 = r.pos_req("f2")?;
            if (f2 - f1).abs() <= 1e-9 * f1.max(f2) {
                return Err(r.err("f2", format!("must differ from f1 = {f1}")));
            }
            let xi1 = r.ratio("xi1", r.f64_req("xi1")?)?;
            let xi2 = r.ratio("xi2", r.f64_req("xi2")?)?;
            let d = Damping::Rayleigh { f1, f2, xi1, xi2 };
            // alpha < 0 or beta < 0 would make some mode's damping negative.
            for (k, f) in [("f1", f1.min(f2) * 1e-3), ("f2", f1.max(f2) * 1e3)] {
                if d.ratio(2.0 * std::f64::consts::PI * f) < 0.0 {
                    return Err(r.err(k, "these two ratios give negative damping to some modes (α or β < 0)"));
                }
            }
            d
        }
        (None, None) => return Err(n.err("damping_ratio", "required key is missing (or give [bridge.rayleigh])")),
    })
}

/// `bridge.dead_load_moment`, which excludes `superimposed_dead_load`.
fn dead_load_moment(n: &Node) -> Result<Option<f64>, InputError> {
    match (n.f64("dead_load_moment")?, n.has("superimposed_dead_load")) {
        (Some(_), true) => Err(n.err(
            "superimposed_dead_load",
            "give either dead_load_moment (at the section) or superimposed_dead_load (added to self-weight), not both",
        )),
        (Some(m), false) => Ok(Some(n.non_negative("dead_load_moment", m)?)),
        (None, _) => Ok(None),
    }
}

/// `bridge.residual_flexibility`: only `false` in this version.
fn residual_flexibility(n: &Node) -> Result<bool, InputError> {
    match n.table.get("residual_flexibility") {
        None => Ok(false),
        Some(Value::Boolean(false)) => Ok(false),
        Some(Value::Boolean(true)) => Err(n.err(
            "residual_flexibility",
            "true is not available in this version (the plain modal model is the reference; \
             docs/model.md, \"What N harmonics leave out\")",
        )),
        Some(other) => Err(n.err("residual_flexibility", format!("expected true or false, got {}", type_name(other)))),
    }
}

fn per_girder(n: &Node, k: &str, values: Vec<f64>, girders: usize) -> Result<Vec<f64>, InputError> {
    for (j, v) in values.iter().enumerate() {
        if *v <= 0.0 {
            return Err(n.err(&format!("{k}[{j}]"), format!("must be > 0, got {v}")));
        }
    }
    match values.len() {
        1 => Ok(vec![values[0]; girders]),
        m if m == girders => Ok(values),
        m => Err(n.err(k, format!("give one value or one per girder ({girders}), got {m}"))),
    }
}

fn deck(n: &Node, bridge: &Bridge) -> Result<(Deck, BridgeSpec), InputError> {
    let method = n.str("method")?.ok_or_else(|| n.err("method", "required key is missing"))?;
    if method == "given" {
        return given_deck(n);
    }
    if n.has("eta") {
        return Err(n.err("eta", format!("only used with method = \"given\" (method is \"{method}\")")));
    }
    if method != "harmonic" {
        for k in deck_harmonic_only() {
            if n.has(k) {
                return Err(n.err(k, format!("only used with method = \"harmonic\" (method is \"{method}\")")));
            }
        }
    }
    let girders = n.uint("girders")?.ok_or_else(|| n.err("girders", "required key is missing"))?;
    let least = if method == "harmonic" { 1 } else { 2 };
    if !(least..=MAX_GIRDERS).contains(&girders) {
        return Err(n.err("girders", format!("must be between {least} and {MAX_GIRDERS}, got {girders}")));
    }
    let positions = deck_positions(n, girders)?;
    let girder = n.uint("girder")?.ok_or_else(|| n.err("girder", "required key is missing"))?;
    if girder < 1 || girder > girders {
        return Err(n.err("girder", format!("must be between 1 and {girders}, got {girder}")));
    }
    let d = DeckInput { n, bridge, method, girders };
    let spec = match method {
        "eccentric-compression" => {
            d.unused(&["IT", "G", "poisson", "E", "slab_width", "gamma"])?;
            BridgeSpec::Girder(DistributionMethod::EccentricCompression { inertia: d.inertia()? })
        }
        "eccentric-compression-torsion" => {
            d.unused(&["slab_width", "gamma"])?;
            let e = d.e_mod()?;
            BridgeSpec::Girder(DistributionMethod::EccentricCompressionTorsion {
                inertia: d.inertia()?,
                torsion: d.torsion()?,
                e,
                g: d.shear(e)?,
                span: bridge.span,
            })
        }
        "lever" => {
            d.unused(&["I", "IT", "G", "poisson", "E", "slab_width", "gamma"])?;
            BridgeSpec::Girder(DistributionMethod::Lever)
        }
        "harmonic" => {
            d.unused(&["slab_width", "gamma"])?;
            BridgeSpec::Deck(Box::new(harmonic_deck(&d, &positions)?))
        }
        "hinged-plate" => {
            BridgeSpec::Girder(DistributionMethod::HingedPlate { gamma: hinged_plate_gamma(&d, &positions)? })
        }
        other => {
            return Err(n.err(
                "method",
                format!(
                    "unknown method \"{other}\" (expected given, eccentric-compression, \
                     eccentric-compression-torsion, lever, hinged-plate, harmonic)"
                ),
            ))
        }
    };
    // Every method's deck ends `overhang` beyond the outer members (the
    // space model resolves its default in `space_deck`).
    let overhang = n.f64("overhang")?.map(|o| n.non_negative("overhang", o)).transpose()?;
    Ok((Deck { positions, girder: girder - 1, overhang }, spec))
}

/// `deck.method = "given"`: η stated, no geometry.
fn given_deck(n: &Node) -> Result<(Deck, BridgeSpec), InputError> {
    let eta = n.f64_req("eta")?;
    // A coefficient above 1 is possible for an edge girder under a
    // cantilevered wheel line (lever rule); 2 is far beyond any deck.
    if !(eta > 0.0 && eta <= 2.0) {
        return Err(n.err("eta", format!("must be in (0, 2], got {eta}")));
    }
    for k in ["girders", "spacing", "positions", "I", "IT", "G", "poisson", "slab_width", "gamma", "overhang"] {
        if n.has(k) {
            return Err(n.err(k, "not used with method = \"given\" (η is stated: the deck has no geometry)"));
        }
    }
    for k in deck_harmonic_only() {
        if n.has(k) {
            return Err(n.err(k, "only used with method = \"harmonic\" (the space model)"));
        }
    }
    let girder = match n.uint("girder")? {
        None => 0,
        Some(0) => return Err(n.err("girder", "girders are numbered from 1, got 0")),
        Some(g) => g - 1,
    };
    let deck = Deck { positions: vec![0.0], girder, overhang: None };
    Ok((deck, BridgeSpec::Girder(DistributionMethod::Given(eta))))
}

/// `deck.positions`, or `deck.spacing` from girder 1, of `girders` members.
fn deck_positions(n: &Node, girders: usize) -> Result<Vec<f64>, InputError> {
    Ok(match (n.f64_list("positions")?, n.f64("spacing")?) {
        (Some(_), Some(_)) => return Err(n.err("positions", "give either spacing or positions, not both")),
        (Some(p), None) => {
            if p.len() != girders {
                return Err(n.err("positions", format!("has {} entries for {girders} girders", p.len())));
            }
            if p.windows(2).any(|w| w[1] <= w[0]) {
                return Err(n.err("positions", "must be strictly increasing"));
            }
            p
        }
        (None, Some(s)) => {
            let s = n.positive("spacing", s)?;
            (0..girders).map(|j| j as f64 * s).collect()
        }
        (None, None) if girders == 1 => vec![0.0],
        (None, None) => return Err(n.err("spacing", "required key is missing (or give positions)")),
    })
}

/// The `[deck]` table of a method with geometry, and the reads its methods share.
struct DeckInput<'n, 'a> {
    n: &'n Node<'a>,
    bridge: &'n Bridge,
    method: &'n str,
    girders: usize,
}

impl DeckInput<'_, '_> {
    /// `deck.I` per girder, else `bridge.I` (else 1: relative values suffice).
    fn inertia(&self) -> Result<Vec<f64>, InputError> {
        match self.n.f64_list("I")? {
            Some(v) => per_girder(self.n, "I", v, self.girders),
            None => Ok(vec![self.bridge.i.unwrap_or(1.0); self.girders]),
        }
    }

    /// `deck.E`, else `bridge.E`.
    fn e_mod(&self) -> Result<f64, InputError> {
        let n = self.n;
        n.pos_opt("E")?.or(self.bridge.e).ok_or_else(|| n.err("E", "required for this method (or give bridge.E)"))
    }

    /// `deck.G`, or from `deck.poisson` with Young's modulus `e`.
    fn shear(&self, e: f64) -> Result<f64, InputError> {
        let n = self.n;
        match (n.pos_opt("G")?, n.f64("poisson")?) {
            (Some(_), Some(_)) => Err(n.err("poisson", "give either G or poisson, not both")),
            (Some(g), None) => Ok(g),
            (None, Some(nu)) if nu > -1.0 && nu < 0.5 => Ok(e / (2.0 * (1.0 + nu))),
            (None, Some(nu)) => Err(n.err("poisson", format!("must be in (-1, 0.5), got {nu}"))),
            (None, None) => Err(n.err("G", "required for this method (or give poisson)")),
        }
    }

    /// `deck.IT` per girder.
    fn torsion(&self) -> Result<Vec<f64>, InputError> {
        let v = self.n.f64_list("IT")?.ok_or_else(|| self.n.err("IT", "required for this method"))?;
        per_girder(self.n, "IT", v, self.girders)
    }

    /// Refuses the keys this method does not read.
    fn unused(&self, keys: &[&str]) -> Result<(), InputError> {
        for k in keys {
            if self.n.has(k) {
                return Err(self.n.err(k, format!("not used with method = \"{}\"", self.method)));
            }
        }
        Ok(())
    }
}

/// γ of `method = "hinged-plate"`: given, or π² E I / (4 G IT) (b / L)² of identical slabs.
fn hinged_plate_gamma(d: &DeckInput, positions: &[f64]) -> Result<f64, InputError> {
    let (n, bridge) = (d.n, d.bridge);
    if positions.windows(3).any(|w| ((w[2] - w[1]) - (w[1] - w[0])).abs() > 1e-9 * (w[2] - w[0])) {
        return Err(n.err("positions", "hinged-plate needs slabs of equal width (uniform spacing)"));
    }
    if let Some(g) = n.f64("gamma")? {
        d.unused(&["I", "IT", "G", "poisson", "E", "slab_width"])?;
        return n.non_negative("gamma", g);
    }
    let pick = |k: &str, v: Vec<f64>| -> Result<f64, InputError> {
        if v.iter().any(|x| (x - v[0]).abs() > 1e-12 * v[0]) {
            return Err(n.err(k, "hinged-plate needs identical slabs (one value)"));
        }
        Ok(v[0])
    };
    let i = pick("I", d.inertia()?)?;
    if !n.has("I") && bridge.i.is_none() {
        return Err(n.err("I", "required for hinged-plate (or give bridge.I, or gamma)"));
    }
    let it = pick("IT", d.torsion()?)?;
    let e = d.e_mod()?;
    let g = d.shear(e)?;
    let b = match n.pos_opt("slab_width")? {
        Some(b) => b,
        None => positions[1] - positions[0],
    };
    Ok(std::f64::consts::PI.powi(2) * e * i / (4.0 * g * it) * (b / bridge.span).powi(2))
}

/// The space model's members, within [`MAX_DECK_MODES`].
fn harmonic_deck(d: &DeckInput, positions: &[f64]) -> Result<SpaceDeck, InputError> {
    let bridge = d.bridge;
    let deck = space_deck(d.n, bridge, positions, |e| d.shear(e))?;
    let per = match deck.connection {
        Connection::Slab { .. } => 2 * positions.len(),
        Connection::Hinge => positions.len() + 1,
        Connection::Rigid => 2,
    };
    if bridge.modes * per > MAX_DECK_MODES {
        return Err(InputError::new(
            d.n.file,
            "bridge.modes",
            format!(
                "{} harmonics × {per} deck modes each = {} deck modes, more than {MAX_DECK_MODES} \
                 (the coupled eigenproblem grows with their square): use fewer harmonics",
                bridge.modes,
                bridge.modes * per
            ),
        ));
    }
    Ok(deck)
}

/// The members and connection of `deck.method = "harmonic"`, per member
/// (each per-member key a scalar or one value per member; `bridge.*` the default).
fn space_deck(
    n: &Node,
    bridge: &Bridge,
    positions: &[f64],
    shear: impl Fn(f64) -> Result<f64, InputError>,
) -> Result<SpaceDeck, InputError> {
    let g = positions.len();
    let list = |k: &str, default: Option<f64>| -> Result<Option<Vec<f64>>, InputError> {
        match n.f64_list(k)? {
            Some(v) => Ok(Some(per_girder(n, k, v, g)?)),
            None => Ok(default.map(|d| vec![d; g])),
        }
    };
    let e_mod = n.pos_opt("E")?.or(bridge.e);
    let ei = match n.f64_list("I")? {
        Some(v) => {
            let e = e_mod.ok_or_else(|| n.err("E", "required with deck.I (or give bridge.E)"))?;
            per_girder(n, "I", v, g)?.into_iter().map(|i| e * i).collect()
        }
        None => vec![bridge.ei; g],
    };
    let mass = list("mass_per_length", Some(bridge.mass_per_length))?.expect("default given");
    let it =
        list("IT", None)?.ok_or_else(|| n.err("IT", "required for method = \"harmonic\" (the members' torsion)"))?;
    let shear_mod = match (n.has("G"), e_mod) {
        (true, _) => shear(0.0)?,
        (false, Some(e)) => shear(e)?,
        (false, None) => return Err(n.err("G", "required for method = \"harmonic\" (or give poisson with E)")),
    };
    let gj: Vec<f64> = it.iter().map(|t| shear_mod * t).collect();
    let overhang = match n.f64("overhang")? {
        Some(o) => n.non_negative("overhang", o)?,
        None if g >= 2 => 0.5 * (positions[1] - positions[0]),
        None => return Err(n.err("overhang", "required with one member (the deck's half width)")),
    };
    let width = |j: usize| -> f64 {
        let lo = if j == 0 { overhang } else { 0.5 * (positions[j] - positions[j - 1]) };
        let hi = if j + 1 == g { overhang } else { 0.5 * (positions[j + 1] - positions[j]) };
        lo + hi
    };
    let polar = match list("polar_mass", None)? {
        Some(p) => p,
        None => (0..g).map(|j| mass[j] * width(j).powi(2) / 12.0).collect(),
    };
    if polar.iter().any(|p| *p <= 0.0) {
        return Err(n.err("polar_mass", "must be > 0 (give it, or a deck of non-zero width)"));
    }
    let connection = connection(n, e_mod)?;
    let y_bottom = list("y_bottom", bridge.y_bottom)?.map_or(vec![None; g], |v| v.into_iter().map(Some).collect());
    let design_moment =
        list("design_moment", bridge.design_moment)?.map_or(vec![None; g], |v| v.into_iter().map(Some).collect());
    Ok(SpaceDeck { connection, ei, gj, mass, polar, y_bottom, design_moment, overhang })
}

/// `deck.connection` of the space model; `e_mod` (Pa) for a slab given by its thickness.
fn connection(n: &Node, e_mod: Option<f64>) -> Result<Connection, InputError> {
    Ok(match n.str("connection")? {
        None => {
            return Err(n.err("connection", "required for method = \"harmonic\" (\"slab\", \"hinge\" or \"rigid\")"))
        }
        Some("slab") => {
            let d = match (n.pos_opt("slab_thickness")?, n.pos_opt("transverse_D")?) {
                (Some(_), Some(_)) => {
                    return Err(n.err("transverse_D", "give either slab_thickness or transverse_D, not both"))
                }
                (Some(t), None) => {
                    let e = e_mod.ok_or_else(|| n.err("E", "required with slab_thickness (or give bridge.E)"))?;
                    e * t.powi(3) / 12.0
                }
                (None, Some(d)) => d,
                (None, None) => {
                    return Err(n.err("slab_thickness", "required for connection = \"slab\" (or give transverse_D)"))
                }
            };
            Connection::Slab { d }
        }
        Some(other) => {
            let unknown =
                || n.err("connection", format!("unknown connection \"{other}\" (expected slab, hinge, rigid)"));
            if !matches!(other, "hinge" | "rigid") {
                return Err(unknown());
            }
            // slab_thickness / transverse_D are read only by "slab"; they are
            // accepted beside "hinge" and "rigid" so that `deck.connection`
            // can be a sweep axis over one base file.
            for k in ["slab_thickness", "transverse_D"] {
                if n.has(k) {
                    n.positive(k, n.f64(k)?.unwrap_or(1.0))?;
                }
            }
            if other == "hinge" {
                Connection::Hinge
            } else {
                Connection::Rigid
            }
        }
    })
}

fn axle(n: &Node, base: Option<&Axle>) -> Result<Axle, InputError> {
    let get = |k: &str, fallback: Option<f64>| -> Result<f64, InputError> {
        n.f64(k)?.or(fallback).ok_or_else(|| n.err(k, "required key is missing"))
    };
    let a = Axle {
        // With axle loads the offset follows from the CG (set by the caller).
        offset: if n.has("load") { 0.0 } else { get("offset", base.map(|b| b.offset))? },
        mass: n.positive("mass", get("mass", base.map(|b| b.mass))?)?,
        suspension_stiffness: n
            .positive("suspension_stiffness", get("suspension_stiffness", base.map(|b| b.suspension_stiffness))?)?,
        suspension_damping: n.non_negative(
            "suspension_damping",
            get("suspension_damping", Some(base.map_or(0.0, |b| b.suspension_damping)))?,
        )?,
        tire_stiffness: n.positive("tire_stiffness", get("tire_stiffness", base.map(|b| b.tire_stiffness))?)?,
        tire_damping: n
            .non_negative("tire_damping", get("tire_damping", Some(base.map_or(0.0, |b| b.tire_damping)))?)?,
        roll_inertia: n.pos_opt("roll_inertia")?.or(base.and_then(|b| b.roll_inertia)),
    };
    Ok(a)
}

fn vehicle(n: &Node, needs_track: bool, space: bool) -> Result<Vehicle, InputError> {
    let base = match n.str("preset")? {
        None => None,
        Some(name) => Some(preset::vehicle(name).ok_or_else(|| {
            n.err("preset", format!("unknown preset \"{name}\" (known: {})", preset::NAMES.join(", ")))
        })?),
    };
    let loads = axle_loads(n)?;
    let body_mass = match &loads {
        Some(l) => {
            if n.has("body_mass") {
                return Err(n.err("body_mass", "given with axle loads: the body mass follows from the loads"));
            }
            l.body_weight / STANDARD_GRAVITY
        }
        None => n
            .f64("body_mass")?
            .or(base.as_ref().map(|b| b.body_mass))
            .ok_or_else(|| n.err("body_mass", "required key is missing (or give every axle's load and position)"))?,
    };
    let body_mass = n.positive("body_mass", body_mass)?;
    let pitch_inertia = match (n.f64("pitch_inertia")?, &base) {
        (Some(i), _) => n.positive("pitch_inertia", i)?,
        // A preset's body made heavier keeps its radius of gyration.
        (None, Some(b)) => b.pitch_inertia * body_mass / b.body_mass,
        (None, None) => return Err(n.err("pitch_inertia", "required key is missing")),
    };
    let track = match (n.f64("track")?, &base) {
        (Some(t), _) => n.non_negative("track", t)?,
        (None, Some(b)) => b.track,
        (None, None) if needs_track => return Err(n.err("track", "required key is missing")),
        (None, None) => 0.0,
    };
    let mut axles = vehicle_axles(n, base.as_ref())?;
    let given_axle_loads = match &loads {
        None => None,
        Some(l) => Some(place_by_loads(n, l, &mut axles)?),
    };
    check_axles(n, &axles, given_axle_loads.is_some())?;
    let roll_inertia =
        match (n.f64("roll_inertia")?, base.as_ref().and_then(|b| b.roll_inertia.map(|r| (r, b.body_mass)))) {
            (Some(r), _) => Some(n.positive("roll_inertia", r)?),
            // A preset's body made heavier keeps its radius of gyration in roll too.
            (None, Some((r, m))) => Some(r * body_mass / m),
            (None, None) if space => {
                return Err(n.err("roll_inertia", "required for deck.method = \"harmonic\" (the body rolls)"))
            }
            (None, None) => None,
        };
    let suspension_track = n.pos_opt("suspension_track")?;
    if space && track <= 0.0 {
        return Err(n.err("track", "must be > 0 for deck.method = \"harmonic\" (two wheel lines)"));
    }
    Ok(Vehicle {
        preset: n.str("preset")?.map(String::from),
        body_mass,
        pitch_inertia,
        track,
        axles,
        given_axle_loads,
        roll_inertia,
        suspension_track,
    })
}

/// `[[vehicle.axles]]` (each entry over the preset's axle of its rank), or the preset's; at least two.
fn vehicle_axles(n: &Node, base: Option<&Vehicle>) -> Result<Vec<Axle>, InputError> {
    let axles = match n.table.get("axles") {
        None => match base {
            Some(b) => b.axles.clone(),
            None => return Err(n.err("axles", "required: at least two [[vehicle.axles]]")),
        },
        Some(Value::Array(list)) => {
            let mut out = Vec::with_capacity(list.len());
            for (j, v) in list.iter().enumerate() {
                let key = format!("axles[{}]", j + 1);
                let Value::Table(t) = v else {
                    return Err(n.err(&key, format!("expected a table, got {}", type_name(v))));
                };
                let child = Node::open(n.file, n.key(&key), t, AXLE)?;
                out.push(axle(&child, base.and_then(|b| b.axles.get(j)))?);
            }
            out
        }
        Some(other) => return Err(n.err("axles", format!("expected an array of tables, got {}", type_name(other)))),
    };
    if axles.len() < 2 {
        return Err(n.err("axles", format!("at least two axles are required, got {}", axles.len())));
    }
    Ok(axles)
}

/// Sets the axles' offsets from the CG that the weighbridge loads `l` put
/// there; returns the loads as given, N.
fn place_by_loads(n: &Node, l: &AxleLoads, axles: &mut [Axle]) -> Result<Vec<f64>, InputError> {
    if l.loads.len() != axles.len() {
        return Err(n.err("axles", "give load and position on every axle, or on none"));
    }
    // A weighbridge reads in standard gravity, whatever `solver.gravity` says.
    let g = STANDARD_GRAVITY;
    // The body rests on each axle's suspension with the axle load
    // less the axle's own weight; its CG is where those balance.
    let sprung: Vec<f64> = l.loads.iter().zip(axles.iter()).map(|(p, a)| p - a.mass * g).collect();
    for (j, s) in sprung.iter().enumerate() {
        if *s <= 0.0 {
            return Err(n.err(
                &format!("axles[{}].load", j + 1),
                format!("{} N does not exceed the axle's own weight {:.1} N", l.loads[j], axles[j].mass * g),
            ));
        }
    }
    let total: f64 = sprung.iter().sum();
    let x_cg = sprung.iter().zip(&l.positions).map(|(s, p)| s * p).sum::<f64>() / total;
    for (a, p) in axles.iter_mut().zip(&l.positions) {
        a.offset = x_cg - p;
    }
    Ok(l.loads.clone())
}

/// At most 16 axles, each within [`MAX_AXLE_OFFSET`] of the CG, no two at one offset.
fn check_axles(n: &Node, axles: &[Axle], by_loads: bool) -> Result<(), InputError> {
    if axles.len() > 16 {
        return Err(n.err("axles", format!("at most 16 axles are supported, got {}", axles.len())));
    }
    for (j, a) in axles.iter().enumerate() {
        if a.offset.abs() > MAX_AXLE_OFFSET {
            let k = if by_loads { "position" } else { "offset" };
            return Err(n.err(
                &format!("axles[{}].{k}", j + 1),
                format!("axle {} m from the CG: more than {MAX_AXLE_OFFSET} m, not a truck", a.offset),
            ));
        }
    }
    for j in 1..axles.len() {
        if axles[..j].iter().any(|a| (a.offset - axles[j].offset).abs() < 1e-9) {
            return Err(n.err(&format!("axles[{}].offset", j + 1), "two axles at the same offset"));
        }
    }
    Ok(())
}

/// Static axle loads (N) and positions behind the first axle (m), as given.
struct AxleLoads {
    loads: Vec<f64>,
    positions: Vec<f64>,
    /// Σ loads − Σ axle weights is the body's weight, N (set by the caller).
    body_weight: f64,
}

/// Reads `load` and `position` of every `[[vehicle.axles]]` entry, if given
/// (all or none), with the body weight they imply.
fn axle_loads(n: &Node) -> Result<Option<AxleLoads>, InputError> {
    let Some(Value::Array(list)) = n.table.get("axles") else {
        return Ok(None);
    };
    let tables: Vec<&Table> = list.iter().filter_map(|v| v.as_table()).collect();
    let with = tables.iter().filter(|t| t.contains_key("load") || t.contains_key("position")).count();
    if with == 0 {
        return Ok(None);
    }
    let mut loads = Vec::new();
    let mut positions = Vec::new();
    let mut weight = 0.0;
    for (j, t) in tables.iter().enumerate() {
        let child = Node { file: n.file, path: n.key(&format!("axles[{}]", j + 1)), table: t };
        if with != tables.len() || !t.contains_key("load") || !t.contains_key("position") {
            let k = if t.contains_key("load") { "position" } else { "load" };
            return Err(child.err(k, "required on every axle when axle loads describe the vehicle"));
        }
        if t.contains_key("offset") {
            return Err(child.err("offset", "given with a load and position: the offset follows from the loads"));
        }
        let p = child.pos_req("load")?;
        let x = child.f64_req("position")?;
        if j == 0 && x != 0.0 {
            return Err(child.err("position", format!("the first axle is the reference: must be 0, got {x}")));
        }
        if j > 0 && x <= positions[j - 1] {
            return Err(child.err("position", "positions must increase from the front axle backward"));
        }
        let m = child.f64("mass")?.ok_or_else(|| child.err("mass", "required key is missing"))?;
        weight += p - m * STANDARD_GRAVITY;
        loads.push(p);
        positions.push(x);
    }
    Ok(Some(AxleLoads { loads, positions, body_weight: weight }))
}

fn bump(n: &Node, bridge: &Bridge, vehicle: &Vehicle) -> Result<Bump, InputError> {
    let height = n.non_negative("height", n.f64_req("height")?)?;
    let axles = match n.table.get("axles") {
        None => return Err(n.err("axles", "required key is missing (1-based axle numbers on the obstacle)")),
        Some(Value::Array(a)) => {
            let mut out = Vec::new();
            for (j, v) in a.iter().enumerate() {
                let k = match v {
                    Value::Integer(i) => *i,
                    other => {
                        return Err(
                            n.err(&format!("axles[{j}]"), format!("expected an integer, got {}", type_name(other)))
                        )
                    }
                };
                if k < 1 || k as usize > vehicle.axles.len() {
                    return Err(n.err(
                        "axles",
                        format!("axle {k} does not exist (the vehicle has axles 1..={})", vehicle.axles.len()),
                    ));
                }
                out.push(k as usize - 1);
            }
            if out.is_empty() {
                return Err(n.err("axles", "at least one bumped axle is required"));
            }
            if out.windows(2).any(|w| w[1] <= w[0]) {
                return Err(n.err("axles", "axle numbers must be strictly increasing"));
            }
            out
        }
        Some(Value::Integer(i)) => {
            return Err(n.err("axles", format!("expected an array, e.g. axles = [{i}]")));
        }
        Some(other) => return Err(n.err("axles", format!("expected an array of integers, got {}", type_name(other)))),
    };
    let x = n.f64("x")?.unwrap_or(bridge.span / 2.0);
    let lateral = n.f64("lateral")?.unwrap_or(0.0);
    let facing = match n.str("facing")?.unwrap_or("+x") {
        "+x" => Facing::PlusX,
        "-x" => Facing::MinusX,
        other => return Err(n.err("facing", format!("expected \"+x\" or \"-x\", got \"{other}\""))),
    };
    let sides = match n.str("sides")?.unwrap_or("both") {
        "both" => Sides::Both,
        "left" => Sides::Left,
        "right" => Sides::Right,
        other => return Err(n.err("sides", format!("expected \"both\", \"left\" or \"right\", got \"{other}\""))),
    };
    let release = release(n, height, &axles)?;
    Ok(Bump { height, axles, x, lateral, facing, sides, release })
}

/// `bump.release`, with `bump.speed` and `bump.tire_radius` for the roll-off.
fn release(n: &Node, height: f64, axles: &[usize]) -> Result<Release, InputError> {
    match n.str("release")?.unwrap_or("instant") {
        "instant" => {
            for k in ["speed", "tire_radius"] {
                if n.has(k) {
                    return Err(n.err(k, "only used with bump.release = \"roll-off\"".to_string()));
                }
            }
            Ok(Release::Instant)
        }
        "roll-off" => {
            let speed = match n.f64("speed")? {
                None => return Err(n.err("speed", "required with bump.release = \"roll-off\" (m/s)".to_string())),
                Some(v) if v > 0.0 && v.is_finite() => v,
                Some(v) => return Err(n.err("speed", format!("must be a positive speed in m/s, got {v}"))),
            };
            let tire_radius = match n.f64("tire_radius")? {
                None => 0.5,
                Some(r) if r > 0.0 && r.is_finite() => r,
                Some(r) => return Err(n.err("tire_radius", format!("must be a positive radius in m, got {r}"))),
            };
            if height >= tire_radius {
                return Err(n.err(
                    "tire_radius",
                    format!("must exceed bump.height ({height} m): the wheel rolls over the obstacle's edge"),
                ));
            }
            if axles.len() != 1 {
                return Err(n.err(
                    "release",
                    "roll-off needs exactly one bumped axle (a second one would reach the edge later, while the \
                     model keeps the truck in place)"
                        .to_string(),
                ));
            }
            Ok(Release::RollOff(RollOff { speed, tire_radius }))
        }
        other => Err(n.err("release", format!("expected \"instant\" or \"roll-off\", got \"{other}\""))),
    }
}

fn check_axles_on_deck(sc: &Scenario, n: &Node) -> Result<(), InputError> {
    let xs = sc.axle_positions();
    let l = sc.bridge.span;
    for &k in &sc.bump.axles {
        if xs[k] < 0.0 || xs[k] > l {
            let key = if k == sc.bump.axles[0] { "x" } else { "axles" };
            return Err(
                n.err(key, format!("bumped axle {} stands at x = {:.4} m, off the bridge [0, {l}]", k + 1, xs[k]))
            );
        }
    }
    Ok(())
}

/// The truck's wheel lines must stand on the deck, and the studied girder
/// must carry a share of its load (η > 0: the model's girder mass is m̄ L / 2η).
fn check_lateral(sc: &Scenario, n: &Node) -> Result<(), InputError> {
    let method = match &sc.bridge_model {
        BridgeSpec::Girder(method) => Some(method),
        BridgeSpec::Deck(_) => None,
    };
    let overhang = match &sc.bridge_model {
        BridgeSpec::Deck(d) => Some(d.overhang),
        BridgeSpec::Girder(_) => sc.deck.overhang,
    };
    if let Some((lo, hi)) = crate::distribution::lateral_extent(&sc.deck.positions, overhang) {
        let (e, half) = (sc.bump.lateral, sc.vehicle.track / 2.0);
        if e - half < lo - 1e-9 || e + half > hi + 1e-9 {
            let p = &sc.deck.positions;
            let (first, last) = (p[0], p[p.len() - 1]);
            // The overhang that puts both wheel lines on the deck, rounded up to the mm.
            let need = ((first - (e - half)).max(e + half - last) * 1e3).ceil() / 1e3;
            let edges = match sc.deck.overhang {
                Some(o) => format!("deck.overhang = {o} m beyond the outer members' centrelines"),
                None => "half the outer spacing beyond the outer members' centrelines, the default of deck.overhang"
                    .to_string(),
            };
            return Err(n.err(
                "lateral",
                format!(
                    "{e} m puts the wheel lines at {:.3} and {:.3} m, beyond the deck [{lo:.3}, {hi:.3}] m (its edges: \
                     {edges}). If the deck is that wide, give deck.overhang ≥ {need:.3} m (the deck's edge beyond \
                     the outer members' centrelines); otherwise the truck is off the deck: move it",
                    e - half,
                    e + half,
                ),
            ));
        }
    }
    let Some(method) = method else {
        return Ok(());
    };
    let eta =
        crate::distribution::coefficient(method, &sc.deck.positions, sc.deck.girder, sc.bump.lateral, sc.vehicle.track);
    if eta.is_nan() || eta <= 0.0 {
        return Err(n.err(
            "lateral",
            format!(
                "at {} m girder {} carries no share of the truck (η = {eta:.4}): the η model has no equivalent \
                 beam there; study another girder or lateral position",
                sc.bump.lateral,
                sc.deck.girder + 1
            ),
        ));
    }
    Ok(())
}

fn solver(n: &Node) -> Result<SolverOptions, InputError> {
    let method = match n.str("method")?.unwrap_or("exact") {
        "exact" => Method::Exact,
        "rk4" => Method::Rk4,
        other => return Err(n.err("method", format!("expected \"exact\" or \"rk4\", got \"{other}\""))),
    };
    let contact = match n.str("contact")?.unwrap_or("unilateral") {
        "unilateral" => ContactLaw::Unilateral,
        "bilateral" => ContactLaw::Bilateral,
        other => return Err(n.err("contact", format!("expected \"unilateral\" or \"bilateral\", got \"{other}\""))),
    };
    let moment = match n.str("moment")?.unwrap_or("mode-acceleration") {
        "mode-acceleration" => MomentMethod::ModeAcceleration,
        "modal" => MomentMethod::Modal,
        other => return Err(n.err("moment", format!("expected \"mode-acceleration\" or \"modal\", got \"{other}\""))),
    };
    let dt = n.pos_opt("dt")?.unwrap_or(1e-4);
    let output_dt = n.pos_opt("output_dt")?.unwrap_or(1e-3);
    let t_end = n.pos_opt("t_end")?.unwrap_or(5.0);
    if dt > t_end {
        return Err(n.err("dt", format!("step {dt} s exceeds t_end = {t_end} s")));
    }
    if t_end / dt > 1e9 {
        return Err(n.err("dt", format!("{} steps: use a larger step or a shorter t_end", t_end / dt)));
    }
    if t_end / output_dt > 1e8 {
        return Err(n.err("output_dt", "more than 1e8 history samples"));
    }
    let gravity = n.non_negative("gravity", n.f64("gravity")?.unwrap_or(STANDARD_GRAVITY))?;
    Ok(SolverOptions { method, dt, output_dt, t_end, contact, moment, gravity })
}

fn output(n: &Node, bridge: &Bridge) -> Result<OutputOptions, InputError> {
    let x = n.f64("x")?.unwrap_or(bridge.span / 2.0);
    if !(x > 0.0 && x < bridge.span) {
        return Err(n.err("x", format!("section must lie inside the span (0, {}), got {x}", bridge.span)));
    }
    let accel_cutoff_hz = n.pos_opt("accel_cutoff_hz")?.unwrap_or(100.0);
    Ok(OutputOptions { x, accel_cutoff_hz })
}
