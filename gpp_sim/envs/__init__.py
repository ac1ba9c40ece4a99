"""Gymnasium environments on the episode: ``gpp_sim/Nav-v0`` (:class:`NavEnv`) and its batched
form for ``gymnasium.make_vec`` (:class:`NavVectorEnv`)."""

ENV_ID = "gpp_sim/Nav-v0"


def register() -> None:
    """Register ``gpp_sim/Nav-v0`` with Gymnasium (once)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="gpp_sim.envs.nav:NavEnv",
                           vector_entry_point="gpp_sim.envs.vector:NavVectorEnv")
