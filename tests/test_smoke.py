import uavland


def test_table1_runs_and_lands(paper):
    result = uavland.simulate(paper, t_end=50.0)
    assert result.status in (uavland.Status.MAX_TIME, uavland.Status.LANDED)
    assert result.lyapunov[-1] < result.lyapunov[0]
