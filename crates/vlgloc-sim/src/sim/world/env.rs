//! The builder of each evaluation environment's true world: [`generate`] dispatches to the
//! builders ([`Env`] itself is in [`catalog`](super::catalog), re-exported here, so that the
//! builders can name their environment without importing this dispatcher).

pub use super::catalog::Env;
use super::halls::hall;
use super::model::TrueWorld;
use super::open_plan::{apartment, offices};
use super::store::store;
use super::supermarket::supermarket;
use super::tiny::tiny;

/// Generate the true world of `env` (its layout seed: [`Env::default_layout_seed`]).
pub fn generate(env: Env) -> TrueWorld {
    generate_with_layout(env, env.default_layout_seed())
}

pub fn generate_with_layout(env: Env, layout_seed: u64) -> TrueWorld {
    match env {
        Env::UgUa => hall(env, "column"),
        Env::UgDa => hall(env, "bookshelf"),
        Env::DgUa => offices(layout_seed),
        Env::DgDa => apartment(layout_seed),
        Env::Retail => store(false),
        Env::RetailSubst => store(true),
        Env::Tiny => tiny(),
        Env::Supermarket => supermarket(layout_seed),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worlds_are_deterministic_and_furnished() {
        for env in Env::PAPER {
            let a = generate(env);
            assert_eq!(a, generate(env), "{env}");
            assert!(a.objects.len() >= 10, "{env}: {} objects", a.objects.len());
        }
        let dg = generate(Env::DgDa);
        assert!(dg.labels().len() >= 20, "{:?}", dg.labels());
    }
}
