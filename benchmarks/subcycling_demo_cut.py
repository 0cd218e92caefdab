"""Short nodal-pressure demo cut, h_min 0.004 mm: subcycling off vs on, one process."""
import re, time, json, tempfile
from pfem_skfem.cutting import CuttingRun, demo_scene_path, parse_scene
text = demo_scene_path().read_text().replace('name = "implicit"', 'name = "explicit"')
text = re.sub(r'^formulation = \S+', 'formulation = "nodal_pressure"', text, flags=re.M)
text = re.sub(r'^h_min_mm = \S+', 'h_min_mm = 0.004', text, flags=re.M)
text = re.sub(r'^travel_mm = \S+', 'travel_mm = 0.006', text, flags=re.M)
text = re.sub(r'^steady_window_mm = .*', 'steady_window_mm = [0.003, 0.006]', text, flags=re.M)
text = re.sub(r'^plots = \S+', 'plots = false', text, flags=re.M)
text = re.sub(r'^thermal = \S+', 'thermal = false', text, flags=re.M)
res = {}
for sub in ("false", "true"):
    sc = parse_scene(re.sub(r'^subcycling = \S+', f'subcycling = {sub}', text, flags=re.M))
    with tempfile.TemporaryDirectory() as d:
        run = CuttingRun(sc, out_dir=d)
        c0, w0 = time.process_time(), time.perf_counter()
        summ = run.run()
        res[sub] = dict(cpu=time.process_time() - c0, wall=time.perf_counter() - w0, steps=summ["steps"],
                        steady=summ.get("steady"), sub=summ.get("subcycling"), status=summ["status"])
    print(sub, json.dumps(res[sub], default=str)[:800], flush=True)
