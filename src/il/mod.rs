//! Imitation: the discriminator of the GAIL family, the methods as
//! configurations of one softmax over (expert, non-expert sets, agent), and
//! the adversarial training loop of Algorithm 1, which learns the policy
//! with [`crate::rl`]'s TRPO learner from the discriminator's rewards only;
//! PU-GAIL's positive-unlabelled loss for the same discriminator ([`pu`]);
//! the offline baselines on the same data ([`offline`]); and [`any`], a
//! method or run config of either kind, for the command line and grids.

pub mod any;
pub mod bench;
pub mod classes;
pub mod discriminator;
pub mod method;
pub mod offline;
pub mod pu;
pub mod run;
pub mod trainer;

pub use any::{AnyConfig, AnyMethod};
pub use classes::Class;
pub use discriminator::{Discriminator, DiscriminatorConfig, Inputs, Minibatch};
pub use method::{Method, MethodConfig, MethodSetting};
pub use trainer::{GailConfig, GailStats, GailTrainer};
