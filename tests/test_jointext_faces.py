"""The face diagnostic of maxforce.bayes.sample for the joint families: the fraction of the
draws at each face of the domain, the FaceWarning when the posterior piles against one, and
the sentence in maxforce.report."""
import warnings

import numpy as np
import pytest

import maxforce
from maxforce import bayes, families
from maxforce.families import BandedJointFamily, EdgeMixtureFamily, LogJointFamily
from maxforce.families.logjoint import normalizable_margin


def test_face_distances_are_zero_on_the_faces():
    rows = np.array([[1.995, 0.9, 0.3, 0.5, 0.5, 0.1],    # kappa at 2
                     [0.0, 1.0, 0.0, 1.0, 0.0, 0.0],       # B = 0 on every ray: exponential
                     [0.5, -0.65, 0.58, 0.64, 0.11, 0.3]])  # the paper's fit: inside
    win = LogJointFamily(0.1).window(np.array([[1.0, 0.05], [2.0, 0.1], [0.5, 0.01]]))
    d = LogJointFamily(0.1).faces(rows, win)
    assert d["kappa -> 2"] == pytest.approx([0.005, 2.0, 1.5])
    assert d["normalizability"][1] == 0.0 and d["normalizability"][2] > 0.3
    got = bayes.face_fractions(LogJointFamily(0.1), rows, win)
    assert got == {"kappa -> 2": pytest.approx(1 / 3), "normalizability": pytest.approx(1 / 3)}
    # the margin is B / (B + A^2) where B(u) is smallest (here the vertex u = 0.3 of B(u))
    lam = np.array([1.0, 0.2, 1.0, 1.0, -0.6])
    u = 0.3
    A, B = lam[0] + lam[2] * u, lam[1] + lam[4] * u + lam[3] * u * u
    assert float(normalizable_margin(lam, 1.5)) == pytest.approx(B / (B + A * A), rel=1e-14)
    # the paper's joint (registered "joint") is diagnosed too; a marginal form is not
    jwin = families.JointFamily(0.1).window(np.array([[1.0, 0.05], [2.0, 0.1], [0.5, 0.01]]))
    assert set(bayes.face_fractions(families.JointFamily(0.1), rows[:, 1:], jwin)) == {
        "normalizability"}
    assert bayes.face_fractions(families.MaxentFamily(), rows[:, :2], None) == {}


def _few_on_the_edge(n=2000, n_edge=4, seed=21):
    """Interior contacts from the paper's joint plus a handful exactly on the edge: data
    from (nearly) the boundary member w = 0 of the edge mixture."""
    j = maxforce.coulomb_joint(0.9, 0.3, 0.5, 0.5, 0.1, 1.5)
    x = j.rvs(n, random_state=np.random.default_rng(seed))
    X = np.column_stack([x[:, 0] * 2.0, x[:, 1] * 2.0 * 0.1 / 1.5])
    X[:n_edge, 1] = 0.1 * X[:n_edge, 0]
    return X


def test_a_posterior_piled_against_w_0_warns_and_the_report_says_so(tmp_path):
    fam = EdgeMixtureFamily(0.1)
    with pytest.warns(bayes.FaceWarning, match=r"w -> 0.*no contact on the Coulomb edge") as rec:
        idata = bayes.sample(fam, _few_on_the_edge(), seed=2, steps=400, progress=False,
                             predictive=False, log_likelihood=False)
    w = [r.message for r in rec if isinstance(r.message, bayes.FaceWarning)]
    assert [m.face for m in w] == ["w -> 0"] and w[0].fraction >= bayes.FACE_PILE
    assert w[0].family == "joint-edge" and w[0].tol == bayes.FACE_TOL
    # the posterior of w is Beta(n_e + 1, n_i + 1) = Beta(5, 1997): nearly all of it < 0.01
    frac = dict(zip(idata.attrs["faces"], idata.attrs["face_fraction"]))
    assert frac["w -> 0"] > 0.9 and frac["w -> 1"] == 0.0
    assert idata.attrs["piled_faces"] == ["w -> 0"]
    # the report of that posterior (two of its variables: the pair plot of all nine would
    # cost seconds and test nothing more here)
    import arviz as az
    small = az.InferenceData(posterior=idata.posterior[["w", "ea_s"]])
    small.attrs.update(idata.attrs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        maxforce.report({"edge mixture": small}, tmp_path / "r")
    text = (tmp_path / "r" / "index.html").read_text()
    assert "Piles against a face of the domain (w -&gt; 0)" in text
    md = (tmp_path / "r" / "summary.md").read_text()
    assert "Piles against a face of the domain" in md


def test_banded_joint_faces_are_the_joints():
    X = _few_on_the_edge(300)
    B = BandedJointFamily(0.1)
    win = B.window(X)
    th = B.theta_of(B.fit(win), win)
    assert B.faces(th[None], win)["normalizability"][0] == pytest.approx(
        float(normalizable_margin(th, win.cache["slope"])))
    assert LogJointFamily(0.1).default_prior(win)["kappa"].support() == (-np.inf, 2.0)
