"""Prints the timing rounds of scripts/pinocchio_bench.sh (one JSON object per line of FILE).

python summary.py FILE --last   the last round
python summary.py FILE          the medians over all rounds and the ratio Pinocchio / rrs3
"""
import json
import statistics
import sys

TIMINGS = [  # name, rrs3 entry, Pinocchio entries (library build, inline build)
    ("rrs3 bench, 21 batches of 20 ms", "rrs3_bench", "library", "inline"),
    ("2001 batches of 50 us", "rrs3_short", "library_short", "inline_short"),
]


def rrs3_ns(value):
    return value if isinstance(value, (int, float)) else value["id_virtual_work_ns"]


def main():
    rounds = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
    if sys.argv[2:] == ["--last"]:
        r = rounds[-1]
        for name, rk, lk, ik in TIMINGS:
            lib, inl = r[lk], r[ik]
            print(f"round {r['round']}, {name}: rrs3 id_virtual_work_ns {rrs3_ns(r[rk]):.0f}; "
                  f"Pinocchio {lib['pinocchio_id_ns']:.0f} ns (RNEA {lib['rnea_ns']:.0f}, "
                  f"Jacobians {lib['jacobians_ns']:.0f}, solve {lib['solve_ns']:.0f}), "
                  f"inline build {inl['pinocchio_id_ns']:.0f} ns; load {r['load']}")
        return
    med = statistics.median
    for name, rk, lk, ik in TIMINGS:
        rrs3 = med([rrs3_ns(r[rk]) for r in rounds])
        lib = med([r[lk]["pinocchio_id_ns"] for r in rounds])
        inl = med([r[ik]["pinocchio_id_ns"] for r in rounds])
        print(f"{name}, median of {len(rounds)} rounds: rrs3 id_virtual_work_ns {rrs3:.0f} ns; "
              f"Pinocchio {lib:.0f} ns (library), {inl:.0f} ns (inline); "
              f"ratio Pinocchio (faster build) / rrs3 = {min(lib, inl) / rrs3:.2f}")


if __name__ == "__main__":
    main()
