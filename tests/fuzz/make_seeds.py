#!/usr/bin/env python3
"""Writes the hand-made seeds of tests/fuzz/corpus/ (text, ini, carmen, and
the image and YAML seeds of map). Each seed is one selector byte (which
reader of the target gets it, fuzz_inputs.cpp) and then a small valid file.
The binary seeds (rawlog, gridmap) come from relock itself:
tests/fuzz/make_binary_seeds. Run from the repository root."""
import os
import struct
import zlib

root = os.path.join("tests", "fuzz", "corpus")


def seed(target, name, selector, body):
    d = os.path.join(root, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(body, str):
        body = body.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(bytes([selector]) + body)


# text: 0 reads.csv, 1 odo.csv, 2 scans.csv, 3 tags.csv, 4 TUM, 5 relations
seed("text", "reads.csv", 0,
     "t,epc,antenna,phase_rad,rssi_dbm,freq_hz\n"
     "12.003114,E2000017221101441890ABCD,1,2.9134,-61.5,866900000\n"
     "12.013114,E2000017221101441890ABCE,2,0.0001,-70.25,865700000\n"
     "# a comment\n\n"
     "12.023114,E2000017221101441890ABCD,1,6.2831,-55,867500000\n")
seed("text", "reads_crlf_bom.csv", 0,
     "\ufefft,epc,antenna,phase_rad,rssi_dbm,freq_hz\r\n1.5,A,1,1.0,-60,866900000\r\n")
seed("text", "odo_poses.csv", 1,
     "t,x,y,theta\n0.000000,0.0,0.0,0.0\n0.050000,0.01,0.0,0.001\n0.100000,0.02,0.001,0.002\n")
seed("text", "odo_wheels.csv", 1,
     "t,d_left,d_right\n0.0,0.0,0.0\n0.05,0.010,0.011\n0.10,0.0099,0.0101\n")
seed("text", "scans.csv", 2,
     "t,angle_min_rad,angle_step_rad,max_range_m,ranges\n"
     "12.000000,-1.5708,0.7854,12.0,1.532 1.530 0 1.541 11.9\n"
     "12.100000,-1.5708,0.7854,12.0,1.533 1.529 2.0 1.540 11.8 \n")
seed("text", "tags.csv", 3,
     "epc,x,y,z,role\n"
     "E2000017221101441890ABCD,1.20,0.40,0.80,reference\n"
     "E2000017221101441890ABCE,1.60,0.40,0.80,target\n"
     "E2000017221101441890ABCF,,,0.5,target\n"
     "E2000017221101441890ABD0,,,,target\n")
seed("text", "trajectory.tum", 4,
     "# t x y z qx qy qz qw\n"
     "0.000000 0.0 0.0 0 0 0 0.000000000 1.000000000\n"
     "0.100000 0.01 0.002 0 0 0 0.099833417 0.995004165\n")
seed("text", "log.relations", 5,
     "0.0 1.0 0.5 0.01 0 0 0 0.02\n"
     "# comment\n"
     "1.0 2.0 0.49 -0.01 0 0 0 -0.015\n")

# ini: 0 antennas.ini, 1 lidar.ini, 2 run .ini, 3 scenario .ini
seed("ini", "antennas.ini", 0,
     "[antenna_1]\nx=0.0\ny=0.20\nz=0.80\nyaw_deg=90\nbeam_width_deg=100\n\n"
     "[antenna_2]\nx=0.0\ny=-0.20\nz=0.80\nyaw_deg=-90\nbeam_width_deg=100\n")
seed("ini", "lidar.ini", 1, "[lidar]\nx=0.2\ny=0\nz=0.3\nyaw_deg=0\n")
seed("ini", "run.ini", 2,
     "# fuzz seed: the rawlog exists beside it (fuzz_inputs.cpp)\n"
     "[input]\nrawlog = run.rawlog\ninitial_pose = 0.5 1.0 90\n\n"
     "[trackers]\nenabled = odometry lidar rfid fused\n\n"
     "[tags]\nmethod = relock\n")
seed("ini", "run_global.ini", 2,
     "[input]\nrawlog = run.rawlog\ninitial_pose = global\n[trackers]\nenabled = isar\n"
     "[tags]\nmethod = holographic\n")
seed("ini", "scenario.ini", 3,
     "[scenario]\nname = fuzz\nseed = 7\n\n"
     "[world]\nwidth = 6\nheight = 4\nresolution = 0.05\nobstacles = 1 1 1.5 1.5; 3 2 3.5 2.2\n\n"
     "[path]\ntype = straight\nstart = 0.5 2 0\nlength = 3\nspeed = 0.3\n")
seed("ini", "scenario_waypoints.ini", 3,
     "[scenario]\nname = wp\n[path]\ntype = waypoints\nwaypoints = 1 1; 2 1; 2 2\nstart = 1 1 0\n")

# carmen: bit 0 odometry from ODOM lines, bit 1 a given no-return range
flaser = ("PARAM robot_frontlaser_offset 0.1 nohost 0\n"
          "ODOM 0.0 0.0 0.0 0 0 0 99.5 host 99.5\n"
          "FLASER 3 1.0 81.91 2.5 0.1 0.0 0.0 0.0 0.0 0.0 100.000001 host 100.1\n"
          "ODOM 0.5 0.0 0.0 0.5 0 0 100.2 host 100.2\n"
          "FLASER 3 1.1 1.2 1.3 1.1 0.0 1.0 1.0 0.0 1.0 100.250000 host 100.3\n"
          "ODOM 1.0 0.0 0.0 0.5 0 0 100.4 host 100.4\n")
seed("carmen", "flaser.clf", 0, "# CARMEN log\n" + flaser)
seed("carmen", "odom.clf", 1, flaser)
head = "ROBOTLASER1 0 -0.785398 1.570796 0.392699 30.0 0.01 0 5 1.0 2.0 30.0 4.0 5.0"
tail = " 1.2 0.0 0.0 1.0 0.0 0.0 0.3 0.0 0.5 0.2"
seed("carmen", "robotlaser1.clf", 2,
     "# robotlaser\n" + head + " 2 7 8" + tail + " 0.0 200.000000 host 200.0\n" + head + tail +
     " 201.000000 host 201.0\nFLASER 2 1 1 0 0 0 0 0 0 200.5 host 200.5\n")
seed("carmen", "reordered.clf", 3,
     "PARAM robot_front_laser_max 8.0 nohost 0\n"
     "ODOM 0 0 0 0 0 0 10.0 h 10\nFLASER 2 8.0 1 0 0 0 0 0 0 10.2 h 10\n"
     "ODOM 0.1 0 0 0 0 0 10.3 h 10\nFLASER 2 2 8.0 0.1 0 0 0.1 0 0 10.1 h 10\n"
     "ODOM 0.2 0 0 0 0 0 10.5 h 10\n")


# map: 0 YAML + NUL + its image (map.pgm), 1 png, 2 pgm
def pgm(w, h, pixels):
    return b"P5\n%d %d\n255\n" % (w, h) + bytes(pixels)


def png(w, h, pixels):
    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xffffffff)
    raw = b"".join(b"\0" + bytes(pixels[r * w:(r + 1) * w]) for r in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


room = [0 if x in (0, 5) or y in (0, 3) else (205 if x == 2 and y == 1 else 254) for y in range(4) for x in range(6)]
seed("map", "ros.yaml", 0,
     b"image: map.pgm\nresolution: 0.05\norigin: [-1.0, 2.5, 0.0]\nnegate: 0\n"
     b"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n\0" + pgm(6, 4, room))
seed("map", "ros_negate.yaml", 0,
     b"image: map.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 1\n\0" + pgm(6, 4, room))
seed("map", "image.png", 1, png(6, 4, room))
seed("map", "image.pgm", 2, pgm(6, 4, room))
