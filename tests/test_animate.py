"""``pfem-skfem animate``: the frames of a saved run as an animation (issue 30 item 3).

One short run with six frames; the GIF must hold one image per listed frame at the asked frame
rate, the colour range must be the run's (the same for every frame, over every frame's values in
the fixed window), and bad requests are refused before any frame is drawn.
"""

import json
import re

import numpy as np
import pytest

from pfem_skfem.cutting import main
from pfem_skfem.cutting.saved.animate import animate_run, chip_animation
from pfem_skfem.io import VTKSeries, read_frame

from conftest import coarse_scene

PIL = pytest.importorskip("PIL.Image")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from pfem_skfem.cutting import run_scene

    out = tmp_path_factory.mktemp("anim") / "run"
    scene = coarse_scene("implicit", travel=0.01, output={"frame_every_mm": 0.002})
    assert run_scene(scene, out, progress=False)["status"] == "completed"
    return out


def test_one_image_per_frame_and_one_colour_range_for_the_run(run, capsys):
    listed = VTKSeries(run / "frames", name="frame").frames
    assert len(listed) == 6                        # t = 0 and every 0.002 mm of 0.01 mm
    assert main(["animate", str(run), "--fps", "5"]) == 0
    info = json.loads(capsys.readouterr().out)
    gif = run / "chip_temperature.gif"
    assert info["out"] == str(gif) and info["frames"] == 6 and info["unit"] == "K"
    with PIL.open(gif) as im:
        assert im.n_frames == 6
        assert im.info["duration"] == pytest.approx(1000 / 5, abs=10)   # GIF stores centiseconds
    # the fixed range is the extreme temperatures in the window over every frame (not one frame)
    x0, x1, y0, y1 = info["window_mm"]
    lo, hi = np.inf, -np.inf
    per_frame = []
    for f in listed:
        points, _, pd, _, _ = read_frame(run / "frames" / f.file)
        inside = ((points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0)
                  & (points[:, 1] <= y1))
        v = pd["temperature"][inside]
        per_frame.append(v.max())
        lo, hi = min(lo, v.min()), max(hi, v.max())
    assert info["clim"] == pytest.approx([lo, hi], rel=1e-12)
    assert per_frame[0] < hi                       # the first frame alone would give another bar
    # the window holds the tool's travel: first and last tip both inside it
    from pfem_skfem.cutting import parse_scene

    tool0 = parse_scene((run / "scene.toml").read_text()).tool()
    for t in (listed[0].time, listed[-1].time):
        cx, cy = tool0.position(t).lowest_point
        assert x0 < cx < x1 and y0 < cy < y1


def test_a_signed_field_is_centred_and_the_notebook_gets_the_animation(run):
    anim, info = chip_animation(run, "pressure")
    lo, hi = info["clim"]
    assert lo == -hi and hi > 0
    # what a notebook (and the docs gallery) shows: the frames embedded as JavaScript HTML
    html = anim.to_jshtml()
    assert info["frames"] == 6 and len(re.findall(r"frames\[\d+\] = ", html)) == 6
    import matplotlib.pyplot as plt
    plt.close(anim._fig)


def test_bad_requests_are_refused_before_drawing(run, tmp_path, capsys):
    assert main(["animate", str(run), "--field", "temprature"]) == 2
    err = capsys.readouterr().err
    assert "--field 'temprature' is not a field" in err and "temperature" in err
    assert main(["animate", str(run), "--out", str(tmp_path / "chip.avi")]) == 2
    assert ".gif or .mp4" in capsys.readouterr().err
    assert main(["animate", str(run), "--fps", "0"]) == 2
    assert "--fps = 0 must be > 0" in capsys.readouterr().err
    assert main(["animate", str(tmp_path / "nothing")]) == 2
    assert "run folder not found" in capsys.readouterr().err
    from matplotlib import animation
    if not animation.writers.is_available("ffmpeg"):
        assert main(["animate", str(run), "--out", str(tmp_path / "chip.mp4")]) == 2
        assert "needs ffmpeg" in capsys.readouterr().err
    assert not list(tmp_path.glob("chip*"))


def test_a_run_folder_with_its_animation_is_still_the_runs(run, tmp_path):
    """The default animation file is a run output: ``--overwrite`` clears the folder."""
    from pfem_skfem.cutting.run import foreign_entries

    out = animate_run(run, "eps_p", fps=4)["out"]
    assert out.endswith("chip_eps_p.gif") and foreign_entries(run) == []
