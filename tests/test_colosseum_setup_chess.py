"""SetupChess-v1: the variation is how many pieces are displaced, and success needs every piece on its square."""
from __future__ import annotations

from tests.test_colosseum_suite import _teleport, make_state_env


def test_displaced_count_follows_the_variation_and_every_piece_must_be_home():
    env = make_state_env("SetupChess-v1")
    u = env.unwrapped
    for variation in range(3):
        env.reset(seed=5, options={"variation": variation})
        moved = u.displaced_pieces()
        assert len(moved) == variation + 1
        assert int(u.evaluate()["pieces_home"][0]) == len(u.pieces) - len(moved)
    homes = u.home_squares()[0].numpy()
    for k in moved[:-1]:
        _teleport(u.pieces[k], homes[k])
    assert not bool(u.evaluate()["success"][0])
    _teleport(u.pieces[moved[-1]], homes[moved[-1]])
    assert bool(u.evaluate()["success"][0])
    env.close()
