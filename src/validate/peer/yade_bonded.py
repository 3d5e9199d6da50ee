
O.dt = DT
ids = []
for (x, y, R, m, vx, vy, grp) in P:
    wall = grp != 0
    mat = O.materials.append(CohFrictMat(young=KN / R, poisson=KT / KN, density=1000.0,
        frictionAngle=math.atan(MU_WALL if wall else MU), isCohesive=True, fragile=True,
        normalCohesion=1e30, shearCohesion=1e30, momentRotationLaw=False))
    b = utils.sphere((x, y, 0.0), R, material=mat, fixed=wall)
    b.state.blockedDOFs = 'xyzXYZ' if wall else 'zXYZ'
    b.state.mass = m
    b.groupMask = 3 if wall else 1
    ids.append(O.bodies.append(b))
FREE = [k for k in ids if P[k][6] == 0]
ROWS = [[k for k in ids if P[k][6] == g] for g in (2, 1, 3, 4)]
MASS = sum(P[k][3] for k in FREE)

engines = [ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=FDET, label='bo1')], avoidSelfInteractionMask=2, label='coll'),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=FDET, avoidGranularRatcheting=False, label='ig2')],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False, label='ip2')],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(label='law2')])]
if NU > 0:
    engines.append(LinearDragEngine(ids=FREE, nu=NU))
# getStress(1.0) of an output step at x_n, before NewtonIntegrator moves the bodies to x_{n+1}.
WANT = [False]
STRESS = [None]
def grab():
    if WANT[0]:
        STRESS[0] = utils.getStress(1.0)
        WANT[0] = False
if MODE == 'case':
    engines.append(PyRunner(command='grab()', iterPeriod=1, label='grabber'))
engines.append(NewtonIntegrator(damping=0.0, gravity=(0, -G, 0), label='newton'))
O.engines = engines

# Bonding evaluation at x_0 with every velocity 0 (no shear increment).
for b in O.bodies:
    b.state.vel = Vector3(0, 0, 0)
newton.dead = True
O.step()
O.forces.f(0, sync=True)
bonds = set(BONDS)
found = set()
found_shear = set()
for i in O.interactions:
    if not i.isReal:
        continue
    key = (min(i.id1, i.id2), max(i.id1, i.id2))
    p = i.phys
    p.kn = KN
    p.ks = KT
    p.shearForce = Vector3(0, 0, 0)
    if key in SHEAR:
        sign = 1.0 if i.id2 == key[1] else -1.0
        p.shearForce = Vector3(sign * SHEAR[key][0], sign * SHEAR[key][1], 0)
        found_shear.add(key)
    if key in bonds:
        p.cohesionBroken = False
        p.fragile = True
        p.cohesionDisablesFriction = True
        p.unp = 0
        p.normalAdhesion = KN * DCRIT
        p.shearAdhesion = KT * DCRIT
        found.add(key)
    else:
        p.cohesionBroken = True
        p.normalAdhesion = 0
        p.shearAdhesion = 0
        if i.geom.penetrationDepth <= 0:
            p.normalForce = Vector3(0, 0, 0)
if found != bonds:
    raise RuntimeError('bonds not detected by YADE: %r' % sorted(bonds - found)[:10])
if len(found_shear) != len(SHEAR):
    raise RuntimeError('pairs with a tangential spring not detected by YADE: %r' % sorted(set(SHEAR) - found_shear)[:10])
ip2.setCohesionNow = False
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
newton.dead = False
F0 = [Vector3(0, 0, 0) for k in ids]
for i in O.interactions:
    if i.isReal:
        g = i.phys.normalForce + i.phys.shearForce
        F0[i.id1] = F0[i.id1] - g
        F0[i.id2] = F0[i.id2] + g
S0 = utils.getStress(1.0)
x0 = [Vector3(b.state.pos) for b in O.bodies]
v0 = [Vector3(P[k][4], P[k][5], 0) for k in ids]
# First half step by the script: v_1/2 = v_0 + dt/2 (F_0 - c v_0)/m + dt/2 g, x_1 = x_0 + dt v_1/2.
CD = [6 * math.pi * NU * P[k][2] for k in ids]
for k in ids:
    b = O.bodies[k]
    if P[k][6] != 0:
        v = v0[k]
    else:
        v = v0[k] + (F0[k] - CD[k] * v0[k]) * (0.5 * DT / P[k][3]) + Vector3(0, -G, 0) * (0.5 * DT)
    b.state.vel = v
    b.state.pos = x0[k] + v * DT

def intact():
    n = 0
    for i in O.interactions:
        if i.isReal and not i.phys.cohesionBroken:
            n += 1
    return n

if MODE == 'bench':
    O.run(WARMUP, True)
    t0 = time.time()
    O.run(STEPS, True)
    secs = time.time() - t0
    print('BENCH steps %d seconds %r free %d bodies %d interactions %d intact %d' % (STEPS, secs, len(FREE), len(ids), len([i for i in O.interactions if i.isReal]), intact()))
else:
    out = open('yade_out.txt', 'w')
    def row(n, fs, xs, vs, s, secs):
        vals = []
        for r in ROWS:
            vals += [sum(fs[k][0] for k in r), sum(fs[k][1] for k in r)]
        vals += [-s[0, 0], -s[0, 1], -s[1, 0], -s[1, 1]]
        ke = sum(0.5 * P[k][3] * vs[k].squaredNorm() for k in FREE)
        ycm = sum(P[k][3] * xs[k][1] for k in FREE) / MASS
        vals += [ke, ycm, intact(), secs]
        out.write('%d %s\n' % (n, ' '.join(repr(float(v)) for v in vals)))
        return vals
    v0 = [Vector3(0, 0, 0) if P[k][6] == 0 else v0[k] for k in ids]
    r0 = row(0, F0, x0, v0, S0, 0.0)
    e_in = E0
    w_top = 0.0
    last_fy = r0[1]
    y0 = r0[13]
    t0 = time.time()
    n = 0
    while n < STEPS:
        if EVERY > 1:
            O.run(EVERY - 1, True)
            n += EVERY - 1
        xb = [Vector3(O.bodies[k].state.pos) for k in ids]
        vb = [Vector3(O.bodies[k].state.vel) for k in ids]
        WANT[0] = True
        O.step()
        n += 1
        fs = [O.forces.f(k) for k in ids]
        vs = [vb[k] if P[k][6] != 0 else (vb[k] + O.bodies[k].state.vel) * 0.5 for k in ids]
        r = row(n, fs, xb, vs, STRESS[0], time.time() - t0)
        if STOP is not None:
            w_top += EVERY * DT * V_TOP * 0.5 * (last_fy + r[1])
            last_fy = r[1]
            inp = E0 + w_top + MASS * G * (y0 - r[13])
            ratio = r[12] / inp if inp > 0 else float('inf')
            if not (ratio < STOP):
                out.write('stop %d energy ratio %r\n' % (n, ratio))
                break
    out.write('end\n')
    out.close()
