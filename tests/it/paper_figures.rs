//! The paper's four figures recomputed: the elastic profiles lie within 2 %
//! of the exact axisymmetric solutions (Hertz, Sneddon's integrals for the
//! rounded cone and punch), the capped profiles are flat at p_max where the
//! elastic ones exceed it, and the capped contact grows with the load.

use asperity::reference::figures::{cases, run};

#[test]
fn paper_figures_match_the_exact_elastic_solutions_and_cap_as_the_paper_shows() {
    for case in cases() {
        let p = run(&case).unwrap();
        if case.elastic {
            let dev = p.deviation.unwrap();
            assert!(dev < 0.02, "{}: elastic profile {:.2} % from the reference", case.name, 100.0 * dev);
            let (a, a_ref) = (p.elastic_radius.unwrap(), p.reference_radius.unwrap());
            assert!((a / a_ref - 1.0).abs() < 0.02, "{}: contact radius {a} vs {a_ref}", case.name);
            let elastic = p.elastic.as_ref().unwrap();
            let capped = p.capped.last().unwrap();
            let mut exceeded = 0;
            for (e, c) in elastic.iter().zip(capped) {
                assert!(*c <= case.pmax, "{}: capped pressure above p_max", case.name);
                if *e > 1.05 * case.pmax {
                    exceeded += 1;
                    assert_eq!(
                        *c, case.pmax,
                        "{}: capped profile not flat at p_max where the elastic one exceeds it",
                        case.name
                    );
                }
            }
            assert!(exceeded > 0, "{}: the elastic pressure never exceeds p_max", case.name);
            assert!(*p.capped_radius.last().unwrap() > a, "{}: the capped contact is not wider", case.name);
        }
        for w in p.capped_radius.windows(2) {
            assert!(w[1] > w[0], "{}: the capped contact does not grow with the load", case.name);
        }
    }
}
