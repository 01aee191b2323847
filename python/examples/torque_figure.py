"""The torque figure of the report: actuator torques along the default trajectory by virtual
work (solid) and Lagrange (dashed), and their difference. Usage: torque_figure.py [OUT.png]"""
import sys
import matplotlib.pyplot as plt
import rrs3

r = rrs3.trajectory(rrs3.Model.default(), rate=1000)  # 9 s, 8 waypoints, SI units
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
for i in range(3):
    top.plot(r.t, r.tau_virtual_work[:, i], f"C{i}", label=f"τ{i + 1} virtual work")
    top.plot(r.t, r.tau_lagrange[:, i], f"C{i}--", label=f"τ{i + 1} Lagrange")
    bottom.plot(r.t, r.tau_lagrange[:, i] - r.tau_virtual_work[:, i], f"C{i}", label=f"Δτ{i + 1}")
top.set(title="Actuator torques by two methods", ylabel="τ (N·m)")
bottom.set(title="Lagrange − virtual work", xlabel="t (s)", ylabel="Δτ (N·m)")
top.legend(ncol=3, fontsize=7), bottom.legend(fontsize=7)
fig.savefig(sys.argv[1] if len(sys.argv) > 1 else "torques.png", dpi=120)
