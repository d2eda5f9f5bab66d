//! A test plugin that misbehaves on purpose, to show the host survives plugin faults. It
//! holds every flap at `angle_deg` until `t_s > fault_time_s`, then, by `fault`:
//! 0 nothing, 1 panics, 2 returns NaN set-points, 3 returns an error status,
//! 4 returns a set-point of 60° (beyond the 45° hard stop), 5 panics in `create`,
//! 6 hangs in `step` (sleeps `hang_s`), 7 hangs in `create` (sleeps `hang_s`).
//! Not an example to copy: see `plugins/template`.

#![warn(missing_docs)]

use flutterlab_plugin_abi::{FlBoardInputs, FlFlapSetpoints, ParamDef, Plugin, export_plugin};

/// The manifest: the host passes the values to `create` in this order.
pub const PARAMS: [ParamDef; 4] = [
    ParamDef {
        name: c"fault",
        unit: c"1",
        description: c"0 none, 1 panic, 2 NaN, 3 error status, 4 out of range, 5 panic in create, \
            6 hang in step, 7 hang in create",
        default_value: 0.0,
        min: 0.0,
        max: 7.0,
    },
    ParamDef {
        name: c"fault_time_s",
        unit: c"s",
        description: c"the fault happens at the first tick with t_s > fault_time_s",
        default_value: 0.5,
        min: 0.0,
        max: 1e6,
    },
    ParamDef {
        name: c"angle_deg",
        unit: c"deg",
        description: c"angle of all flaps before the fault",
        default_value: 0.0,
        min: -30.0,
        max: 30.0,
    },
    ParamDef {
        name: c"hang_s",
        unit: c"s",
        description: c"how long a hang (fault 6 or 7) sleeps before returning",
        default_value: 3600.0,
        min: 0.0,
        max: 1e6,
    },
];

/// One instance: the fault to inject, its time and the flap angle held until then.
pub struct Faulty {
    fault: u32,
    fault_time_s: f64,
    angle_rad: f64,
    hang_s: f64,
}

impl Plugin for Faulty {
    fn create(p: &[f64], _tick_s: f64) -> Result<Self, String> {
        if p[0].fract() != 0.0 {
            return Err(format!("fault must be a whole number, found {}", p[0]));
        }
        if p[0] == 5.0 {
            panic!("faulty plugin: panic in create as asked (fault = 5)");
        }
        if p[0] == 7.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(p[3]));
        }
        Ok(Self {
            fault: p[0] as u32,
            fault_time_s: p[1],
            angle_rad: p[2].to_radians(),
            hang_s: p[3],
        })
    }

    fn step(&mut self, inp: &FlBoardInputs) -> Result<FlFlapSetpoints, String> {
        let mut out = FlFlapSetpoints {
            rad: [self.angle_rad; 8],
        };
        if inp.t_s > self.fault_time_s {
            match self.fault {
                1 => panic!("faulty plugin: panic as asked at t = {} s", inp.t_s),
                2 => out.rad[3] = f64::NAN,
                3 => {
                    return Err(format!(
                        "faulty plugin: error as asked at t = {} s",
                        inp.t_s
                    ));
                }
                4 => out.rad[5] = 60f64.to_radians(),
                6 => std::thread::sleep(std::time::Duration::from_secs_f64(self.hang_s)),
                _ => {}
            }
        }
        Ok(out)
    }

    fn reset(&mut self) {}
}

export_plugin! {
    plugin: Faulty,
    name: c"faulty",
    version: c"0.1.0",
    description: c"test plugin: panics, NaN, error status or out-of-range set-points on demand",
    params: &PARAMS,
}
