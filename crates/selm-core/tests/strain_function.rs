//! `protocol = "function"`: a strain function from outside (here in Rust, as Python's
//! callables are) gives the built-in protocol's numbers bit for bit when it is the same
//! closed form; it is refused under other protocols; a missing function, a non-finite value
//! or a rate past max_rate stops the step with a diagnosis; a restored state re-evaluates it.

mod common;

use selm_core::shear::StrainFunction;
use selm_core::{ShearProtocol, SimError, Simulation};

struct Ramp {
    rate: f64,
    start: f64,
}

impl StrainFunction for Ramp {
    fn at(&mut self, t: f64) -> Result<(f64, f64), String> {
        // ShearProtocol::Steady's closed form, written out
        Ok((self.rate * (t - self.start).max(0.0), self.rate))
    }
}

/// Steady shear at `rate` from t = 0, as a strain function.
fn ramp(rate: f64) -> Box<dyn StrainFunction> {
    Box::new(Ramp { rate, start: 0.0 })
}

fn dimers(shear: ShearProtocol) -> Simulation {
    common::thermal_dimers(shear, selm_core::hydro::Regime::QuasiSteady, 9)
}

#[test]
fn a_function_of_the_steady_closed_form_is_the_steady_protocol_bit_for_bit() {
    let mut a = dimers(ShearProtocol::Steady {
        rate: 0.7,
        start: 0.0,
    });
    let mut b = dimers(ShearProtocol::Function {
        max_rate: 0.7,
        start: 0.0,
    });
    b.set_strain_function(ramp(0.7)).unwrap();
    for _ in 0..400 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.strain(), b.strain());
    assert_eq!(a.shear_rate(), b.shear_rate());
    assert_eq!(a.cell(), b.cell());
    // restored mid-run, the function is evaluated at the restored time
    let state = b.state();
    let mut c = dimers(ShearProtocol::Function {
        max_rate: 0.7,
        start: 0.0,
    });
    c.set_strain_function(ramp(0.7)).unwrap();
    c.restore(state).unwrap();
    for _ in 0..50 {
        b.step().unwrap();
        c.step().unwrap();
    }
    assert_eq!(b.state(), c.state());
}

#[test]
fn bad_functions_stop_with_a_diagnosis() {
    let f = ShearProtocol::Function {
        max_rate: 0.1,
        start: 0.0,
    };
    // no function given
    let e = dimers(f).step().unwrap_err();
    assert!(matches!(e, SimError::StrainFunction { .. }), "{e}");
    assert!(e.to_string().contains("selm.FunctionShear"), "{e}");
    // a rate past max_rate
    let mut s = dimers(f);
    let e = s.set_strain_function(ramp(0.5)).unwrap_err();
    assert!(e.to_string().contains("past shear.max_rate = 0.1"), "{e}");
    // a function under another protocol
    let mut s = dimers(ShearProtocol::None);
    let e = s.set_strain_function(ramp(0.5)).unwrap_err();
    assert!(e.to_string().contains("protocol = \"function\""), "{e}");
    // a failing function: its message
    struct Failing;
    impl StrainFunction for Failing {
        fn at(&mut self, t: f64) -> Result<(f64, f64), String> {
            if t > 1.0 {
                Err("out of range".into())
            } else {
                Ok((if t > 0.5 { f64::NAN } else { 0.0 }, 0.0))
            }
        }
    }
    let mut s = dimers(f);
    s.set_strain_function(Box::new(Failing)).unwrap();
    let mut stopped = None;
    for _ in 0..40 {
        if let Err(e) = s.step() {
            stopped = Some(e);
            break;
        }
    }
    let e = stopped.expect("the NaN stops it");
    assert!(e.to_string().contains("must be finite"), "{e}");
}
