"""`auvsim vehicle new NAME --length-m L --diameter-m D [...] --out DIR`: a vehicle folder from dimensions.

Writes DIR/NAME/NAME.xml (auvsim.vehicles.dimensions: Fossen's spheroid model, as REMUS 100's)
and DIR/NAME/README.md (the inputs, the formulas, the checks), then loads the file as any
vehicle is loaded and reports its mass, buoyancy, top speed (thrust = drag) and the trim
warnings (weight and buoyancy apart by more than dimensions.TRIM_RANGE, the CG not below the
CB). The folder is accepted wherever a vehicle is (`--vehicle DIR/NAME`).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from auvsim import console
from auvsim.dynamics.steady import surge_speed
from auvsim.vehicles.dimensions import Dimensions, readme, trim_warnings, vehicle_xml
from auvsim.vehicles.loader import Vehicle, VehicleConfigError, load_vehicle


def vehicle_warnings(v: Vehicle) -> list[str]:
    """trim_warnings of a loaded vehicle (FRD z of its CG and CB at CO)."""
    return trim_warnings(
        v.mass_kg, v.hydro["hydro_buoyancy"], v.hydro["hydro_gravity"], v.r_cg_frd_m[2], v.hydro["hydro_r_cb"][2]
    )


def make_vehicle(d: Dimensions, out: str | Path, overwrite: bool = False) -> dict:
    """Write the folder, load it back and return a summary (raises ValueError or VehicleConfigError)."""
    folder = Path(out) / d.name
    xml = folder / f"{d.name}.xml"
    if xml.exists() and not overwrite:
        raise ValueError(f"{xml} exists; pass --overwrite to replace it")
    text = vehicle_xml(d)  # checks the dimensions before anything is written
    with tempfile.TemporaryDirectory() as tmp:  # loaded as any vehicle is before it is written
        trial = Path(tmp) / xml.name
        trial.write_text(text)
        v = load_vehicle(trial)
        top = surge_speed(v, v.max_rpm)
    folder.mkdir(parents=True, exist_ok=True)
    xml.write_text(text)
    summary = {
        "file": str(xml),
        "mass_kg": round(v.mass_kg, 3),
        "buoyancy_n": round(float(v.hydro["hydro_buoyancy"]), 2),
        "top_speed_mps": round(top, 3),
        "max_rpm": v.max_rpm,
        "warnings": vehicle_warnings(v),
    }
    (folder / "README.md").write_text(readme(d, summary))
    return summary


def main(argv=None) -> int:
    ap = console.parser(prog="auvsim vehicle", description="Make a vehicle file from dimensions.")
    sub = ap.add_subparsers(dest="what", required=True)
    new = sub.add_parser(
        "new", help="a vehicle folder from a torpedo AUV's dimensions", description=__doc__.split("\n\n")[0]
    )
    new.add_argument("name", help="the vehicle's name (the folder's and the file's)")
    new.add_argument("--length-m", type=float, required=True, help="hull length L [m]")
    new.add_argument("--diameter-m", type=float, required=True, help="hull diameter D [m]")
    new.add_argument("--mass-kg", type=float, help="dry mass [kg] (default: neutrally buoyant spheroid)")
    new.add_argument("--cg-below-cb-m", type=float, help="CG below the CB [m] (default: 0.02 x D / 0.19 m)")
    new.add_argument("--fin-area-m2", type=float, help="area of each fin pair [m^2] (default: REMUS's, scaled by L D)")
    new.add_argument("--prop-diameter-m", type=float, help="propeller diameter [m] (default: 0.14 x D / 0.19 m)")
    new.add_argument("--max-rpm", type=float, help="propeller speed limit [rpm] (default: 1525 x 0.19 m / D)")
    new.add_argument("--out", default=".", help="folder to write NAME/ into")
    new.add_argument("--overwrite", action="store_true", help="replace an existing vehicle file")
    args = ap.parse_args(argv)
    d = Dimensions(
        args.name,
        args.length_m,
        args.diameter_m,
        args.mass_kg,
        args.cg_below_cb_m,
        args.fin_area_m2,
        args.prop_diameter_m,
        args.max_rpm,
    )
    try:
        summary = make_vehicle(d, args.out, args.overwrite)
    except (ValueError, VehicleConfigError, OSError) as exc:
        return console.error("auvsim vehicle new", exc)
    for w in summary["warnings"]:
        console.logger("vehicle").warning(f"warning: {w}")
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
