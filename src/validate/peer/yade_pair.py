
O.dt = DT
ids = []
for (x, y, R, m, vx, vy, driven, c) in P:
    mat = O.materials.append(CohFrictMat(young=KN / R, poisson=KT / KN, density=RHO,
        frictionAngle=math.atan(MU), isCohesive=BONDED, fragile=True, normalCohesion=1e30,
        shearCohesion=1e30, momentRotationLaw=False))
    b = utils.sphere((x, y, 0.0), R, material=mat, fixed=driven)
    b.state.blockedDOFs = 'xyzXYZ' if driven else 'zXYZ'
    b.state.mass = m
    ids.append(O.bodies.append(b))
FREE = [k for k in ids if not P[k][6]]

def damp():
    for k in FREE:
        O.forces.addF(k, -P[k][7] * O.bodies[k].state.vel)

engines = [ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=FDET, label='bo1')], label='coll'),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=FDET, avoidGranularRatcheting=False, label='ig2')],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=BONDED, setCohesionOnNewContacts=False, label='ip2')],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(label='law2')])]
if DAMPING == 'linear-drag':
    engines.append(LinearDragEngine(ids=FREE, nu=NU))
elif DAMPING == 'pyrunner':
    engines.append(PyRunner(command='damp()', iterPeriod=1, initRun=True))
engines.append(NewtonIntegrator(damping=0.0, gravity=(0, 0, 0), label='newton'))
O.engines = engines

def contact_forces():
    f = [Vector3(0, 0, 0) for k in ids]
    for i in O.interactions:
        if not i.isReal:
            continue
        g = i.phys.normalForce + i.phys.shearForce
        f[i.id1] = f[i.id1] - g
        f[i.id2] = f[i.id2] + g
    return f

# Bonding evaluation at x_0 with every velocity 0 (no shear increment): F_0.
for b in O.bodies:
    b.state.vel = Vector3(0, 0, 0)
newton.dead = True
O.step()
O.forces.f(0, sync=True)
bonds = set(BONDS)
found = set()
for i in O.interactions:
    if not i.isReal:
        continue
    key = (min(i.id1, i.id2), max(i.id1, i.id2))
    p = i.phys
    p.kn = KN
    p.ks = KT
    p.shearForce = Vector3(0, 0, 0)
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
if found != bonds:
    raise RuntimeError('bonds not detected by YADE: %r' % sorted(bonds - found))
F0 = contact_forces()
ip2.setCohesionNow = False
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0
newton.dead = False

out = open('yade_out.txt', 'w')
def frame(n, xs, vs, fs):
    for k in ids:
        out.write('%d %d %r %r %r %r %r %r\n' % (n, k, xs[k][0], xs[k][1], vs[k][0], vs[k][1], fs[k][0], fs[k][1]))

x0 = [Vector3(b.state.pos) for b in O.bodies]
v0 = [Vector3(P[k][4], P[k][5], 0) for k in ids]
frame(0, x0, v0, F0)
# First half step by the script: v_1/2 = v_0 + dt/2 (F_0 - c v_0)/m, x_1 = x_0 + dt v_1/2.
for k in ids:
    b = O.bodies[k]
    if P[k][6]:
        v = v0[k]
    else:
        v = v0[k] + (F0[k] - P[k][7] * v0[k]) * (1.0 / P[k][3]) * (0.5 * DT)
    b.state.vel = v
    b.state.pos = x0[k] + v * DT

broken = set()
for n in range(1, STEPS + 1):
    xb = [Vector3(b.state.pos) for b in O.bodies]
    vb = [Vector3(b.state.vel) for b in O.bodies]
    O.step()
    fs = contact_forces()
    for key in sorted(bonds - broken):
        i = O.interactions[key[0], key[1]] if O.interactions.has(key[0], key[1]) else None
        if i is None or not i.isReal:
            out.write('break %d %d %d tension\n' % (n, key[0], key[1]))
            broken.add(key)
        elif i.phys.cohesionBroken:
            out.write('break %d %d %d shear\n' % (n, key[0], key[1]))
            broken.add(key)
    if n % EVERY == 0:
        vs = [vb[k] if P[k][6] else (vb[k] + O.bodies[k].state.vel) * 0.5 for k in ids]
        frame(n, xb, vs, fs)
out.write('end\n')
out.close()
