//! `dem check`: validate a case and print what follows from it.

use crate::CliError;
use dem_core::case::{Readers, Resolved, load_case_file};
use dem_core::protocol::packing_limit::CLOSE;
use std::path::Path;

pub fn check(path: &Path, json: bool, set: &[String]) -> Result<(), CliError> {
    let lc = load_case_file(path, set)?;
    let res = Resolved::new(&lc, &Readers::files())?;
    let r = res.check_report();
    if json {
        println!("{}", serde_json::to_string_pretty(&r).map_err(|e| CliError::failure(e.to_string()))?);
        return Ok(());
    }
    println!("case              {} ({})", r.name, path.display());
    println!(
        "particles         {} (radius {:.4e} .. {:.4e} m, mass {:.4e} kg)",
        r.n_particles, r.radius_min, r.radius_max, r.particle_mass
    );
    let c = &r.container_info;
    let kind = match (c.kind.as_str(), c.center, c.radius, &c.mesh_file) {
        ("cylinder", Some([x, y]), Some(radius), _) => format!(
            "cylinder, radius {radius:.4e} m about ({x:.4e}, {y:.4e}), floor {:.4e} m, height {:.4e} m, {:.4e} m3; box ",
            c.floor, c.height, c.volume
        ),
        ("mesh", _, _, Some(file)) => {
            format!("mesh {file} ({} triangles, {:.4e} m3); box ", c.triangles.unwrap_or(0), c.volume)
        }
        _ => String::new(),
    };
    println!(
        "container         {kind}{:.4e} x {:.4e} x {:.4e} m (final solid fraction {:.3}; densest random packing of these sizes ~{:.3})",
        r.container[0], r.container[1], r.container[2], r.solid_fraction_final_box, r.packing_limit
    );
    if r.protocol.starts_with("grow_in_place") && r.solid_fraction_final_box > r.packing_limit - CLOSE {
        println!(
            "warning           the particles will fill the box to within {CLOSE} of the densest random packing of \
             their sizes: the growth may force overlaps near the end; a taller box leaves room"
        );
    }
    println!("contact law       {} (damping: {})", r.contact_law, r.damping);
    println!("protocol          {}", r.protocol);
    println!("effects on        {}", r.effects.join(", "));
    println!("Rayleigh step     {:.4e} s", r.rayleigh_dt);
    println!("time step         {:.4e} s = {:.3} of the Rayleigh step", r.dt, r.dt_fraction);
    println!(
        "contact duration  {:.4e} s at {} m/s ({:.1} steps per contact)",
        r.contact_duration, r.contact_duration_velocity, r.steps_per_contact
    );
    println!("step policy       {}", r.step_policy);
    if let Some(g) = &r.growth {
        println!("growth            {g}");
    }
    println!("skin              {:.4e} m", r.skin);
    println!("steps to t_end    {} (t_end {} s; stages may end earlier at rest)", r.expected_steps, r.t_end);
    println!(
        "cost              {:.2e} particle-steps at most; snapshots {:.1} MiB",
        r.particle_steps,
        r.snapshot_bytes / (1u64 << 20) as f64
    );
    let mib = |b: f64| b / (1u64 << 20) as f64;
    match r.memory_available {
        Some(a) => println!(
            "memory            {:.0} MiB at the peak at most; {:.0} MiB available",
            mib(r.memory_bytes),
            mib(a)
        ),
        None => println!("memory            {:.0} MiB at the peak at most", mib(r.memory_bytes)),
    }
    Ok(())
}
