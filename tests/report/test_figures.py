"""The figures of invland_lib.report.figures: what they draw, checked on the drawn artists."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import QuadMesh  # noqa: E402

from invland_lib.report import figures as plots  # noqa: E402

V = np.round(np.linspace(1.5, 3.5, 21), 3)
PHI = np.round(np.linspace(30.0, 90.0, 17), 3)


@pytest.fixture
def rates() -> pd.DataFrame:
    """A 21 x 17 grid with a smooth four-leg rate in [0.1, 0.9] and one unique cell, 0.987."""
    v, p = np.meshgrid(V, PHI, indexing="ij")
    four = 0.1 + 0.8 * ((v - 1.5) / 2.0) * np.sin(np.radians(p)) ** 2
    df = pd.DataFrame(
        {"v_mps": v.ravel(), "phi_deg": p.ravel(), "four_leg_rate": four.ravel(), "two_leg_rate": 0.1}
    ).assign(mean_tau_trg_s=0.23, mean_my_nmm=7.9)
    df.loc[(df.v_mps == 2.7) & (df.phi_deg == 41.25), "four_leg_rate"] = 0.987
    return df


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def meshes(ax) -> list[QuadMesh]:
    return [c for c in ax.collections if isinstance(c, QuadMesh)]


def check_cells(ax, rates: pd.DataFrame) -> None:
    """One QuadMesh, one value per (V, phi) cell, each at its own V and phi."""
    (mesh,) = meshes(ax)
    values = np.ma.asarray(mesh.get_array())
    assert values.size == len(V) * len(PHI)
    values = values.reshape(len(V), len(PHI))  # rows = V, columns = phi
    i, j = np.argwhere(values == 0.987)[0]
    assert (V[i], PHI[j]) == (2.7, 41.25) and (values == 0.987).sum() == 1
    # The wedge of cell (i, j) spans half-way to its neighbours in V (radius) and phi (angle).
    corners = mesh.get_coordinates()  # (n_v + 1, n_phi + 1, 2): (theta, r)
    assert corners.shape == (len(V) + 1, len(PHI) + 1, 2)
    np.testing.assert_allclose(np.degrees(np.asarray(corners[i, j : j + 2, 0])), [41.25 - 1.875, 41.25 + 1.875])
    np.testing.assert_allclose(np.asarray(corners[i : i + 2, j, 1]), [2.65, 2.75])
    expected = rates.set_index(["v_mps", "phi_deg"])["four_leg_rate"]
    assert values[3, 5] == pytest.approx(expected[(V[3], PHI[5])])


def test_landing_rate_polar_draws_one_wedge_per_cell(rates):
    fig = plots.landing_rate_polar(rates)
    ax = fig.axes[0]
    assert ax.name == "polar"
    check_cells(ax, rates)
    (mesh,) = meshes(ax)
    assert mesh.get_clim() == (0.0, 1.0)
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "four-leg landing rate"  # the colour bar
    assert [t.get_text() for t in ax.get_xticklabels()] == ["30°", "45°", "60°", "75°", "90°"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["1.5", "2", "2.5", "3", "3.5"]
    np.testing.assert_allclose(np.degrees(ax.get_xlim()), [30.0 - 1.875, 90.0])


def test_missing_cells_stay_blank(rates):
    fig = plots.landing_rate_polar(rates.drop(index=[0, 40]))
    (mesh,) = meshes(fig.axes[0])
    values = np.ma.asarray(mesh.get_array()).reshape(len(V), len(PHI))
    assert values.mask.sum() == 2 and values.mask[0, 0] and values.mask[2, 6]  # row 40 = V[2], PHI[6]
    assert mesh.get_cmap().get_bad()[3] == 0.0  # transparent: nothing is drawn there


def test_panels_and_experiment_comparison_use_the_same_cells(rates):
    fig = plots.landing_rate_panels(rates)
    polar = [ax for ax in fig.axes if ax.name == "polar"]
    assert len(polar) == 4 and all(len(meshes(ax)) == 1 for ax in polar)
    check_cells(polar[0], rates)
    trials = pd.DataFrame({"V_mps": [2.25, 2.75], "phi_deg": [70.0, 40.0], "outcome": ["two_leg", "four_leg"]})
    fig = plots.experiment_comparison(rates, trials)
    check_cells(fig.axes[0], rates)
    offsets = np.concatenate([c.get_offsets() for c in fig.axes[0].collections if not isinstance(c, QuadMesh)])
    assert sorted(map(tuple, np.round(offsets, 6))) == sorted(
        [(round(np.radians(70.0), 6), 2.25), (round(np.radians(40.0), 6), 2.75)]
    )


def test_landing_rate_polar_rejects_bad_input(rates):
    with pytest.raises(ValueError, match="lacks column 'two_leg_rate'"):
        plots.landing_rate_polar(rates.drop(columns="two_leg_rate"), value="two_leg_rate")
    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="needs a polar axes"):
        plots.landing_rate_polar(rates, ax=ax)


def region_table() -> pd.DataFrame:
    d, th, ta = np.meshgrid([0.3, 0.8], np.linspace(0.0, 15.0, 7), np.linspace(0.0, 0.5, 11), indexing="ij")
    mean = 1.0 - 2.0 * ta + 0.01 * th + 0.1 * d
    return pd.DataFrame(
        {
            "d_ceil_m": d.ravel(),
            "theta_x_per_s": th.ravel(),
            "tau_s": ta.ravel(),
            "p_trigger": np.clip(mean, 0.0, 1.0).ravel(),
            "mean_trg": mean.ravel(),
            "threshold": 0.5,
        }
    )


def test_policy_region_draws_the_saved_table():
    region = region_table()
    traj = pd.DataFrame({"theta_x_per_s": [2.0, 4.0], "tau_s": [0.4, 0.25], "triggered_here": [False, True]})
    fig = plots.policy_region(region, trajectories={"a": traj})
    panels = [ax for ax in fig.axes if meshes(ax) and ax.name != "polar" and ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["D_ceil = 0.3 m", "D_ceil = 0.8 m"]
    for ax, d in zip(panels, (0.3, 0.8)):
        (mesh,) = meshes(ax)
        sub = region[region.d_ceil_m == d].pivot(index="tau_s", columns="theta_x_per_s", values="p_trigger")
        np.testing.assert_allclose(np.ma.asarray(mesh.get_array()).reshape(sub.shape), sub.to_numpy())
        assert ax.get_xlim() == (0.0, 15.0) and ax.get_ylim() == (0.0, 0.5)
        assert ax.collections[1:]  # the mean = threshold contour
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['mean_trg'\]"):
        plots.policy_region(region.drop(columns="mean_trg"))
    with pytest.raises(ValueError, match="several thresholds"):
        plots.policy_region(region.assign(threshold=np.where(region.tau_s > 0.2, 0.5, 0.6)))


def test_every_saved_figure_gets_alternative_text(tmp_path):
    """save_figure's alt text (shown in notebooks and the HTML reports): titles and axis labels."""
    import matplotlib.pyplot as plt

    from invland_lib.report.figures import figure_alt_text, save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set(title="Four-leg rate", xlabel="V (m/s)", ylabel="rate")
    assert figure_alt_text(fig, "fig_x") == "Figure fig_x: Four-leg rate (V (m/s), rate)."
    fig.suptitle("Sweep")
    assert figure_alt_text(fig, "fig_x").startswith("Figure fig_x: Sweep; Four-leg rate")
    save_figure(fig, "fig_x", tmp_path)  # outside a notebook: saved, not shown or closed
    assert plt.fignum_exists(fig.number)
    plt.close(fig)
