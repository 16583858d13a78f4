//! PETS's learner as specifications.

use super::*;
use crate::Agent;

/// The greedy action is the training planner's search, nothing less and
/// nothing added: with the same model, observation, warm-start plan and
/// generator, `act` and `predict` choose the same action, step after step.
#[test]
fn training_and_evaluation_planners_choose_the_same_actions() {
    let config = PetsConfig {
        population: 30,
        horizon: 8,
        learning_starts: 100,
        train_freq: 100,
        model_epochs: 3,
        ..PetsConfig::default()
    };
    let env = EnvSource::registered("Pendulum-v1").unwrap();
    let mut agent = Pets::new(config, env, 3).unwrap();
    agent.train(300, &mut crate::Silent).unwrap();
    let ctx = Context {
        global_step: 300,
        run_length: 300,
        episodes: 1,
        masks: None,
    };
    let pets = agent.learner_mut();
    assert!(pets.fits > 0, "the model was fitted");
    pets.eval_planner = pets.planner.clone();
    pets.eval_rng = pets.rng.clone();
    let mut obs = [0.6f32, -0.8, 1.5];
    for _ in 0..5 {
        let mut trained = ActionBatch::default();
        pets.act(&obs, &ctx, &mut trained).unwrap();
        let query = PolicyQuery::greedy(&obs, &[false]);
        let mut unused = drl_nn::init::rng(0);
        let mut predicted = pets.predict(&query, &mut unused).unwrap();
        let Some(PolicyAction::Continuous(greedy)) = predicted.pop() else {
            panic!("Pendulum's actions are continuous");
        };
        assert_eq!(trained.continuous, greedy);
        assert_eq!(pets.planner.plan(), pets.eval_planner.plan());
        obs[2] -= 0.3;
    }
}
