#!/usr/bin/python3
"""ROS 1 end to end (docs/ros.md), on BorealTC runs and a roscore of its own on a free port:

1. scripts/csv_to_bag.py converts 3 runs of each terrain to bags (and their CSV twins: the same
   samples with the bag's nanosecond times);
2. `evaluate` on the folder of bags gives the twins' figures exactly (every number of the JSON but
   the timings), and the original CSV's within what rounding times to 1 ns moves (printed);
3. `underfoot ros` with a model trained on the bags: `rosbag play` of two runs, one after the
   other (a publisher that stops and restarts), with the roscore killed and started again between
   them (the node must register again); the windows the node publishes on ~terrain_json equal
   `underfoot stream` on the same samples, window for window (label, probabilities, smoothing,
   p-value: every field but the latency), and ~terrain (underfoot/Terrain) carries as many;
4. stamps out of order are dropped and counted, a message type the node does not read stops it
   naming the topic and the type;
5. the node's health report: latency from receipt to publication (median, p99) and CPU share;
6. the IMU is played on another topic than the recipe's (/sensors/imu): the parameter
   _imu_topic:=/sensors/imu must move the node's subscription;
7. learning live: `learn SNOW_AGAIN 20` on ~control before a SNOW run is played makes the node's
   --model-out the same file, byte for byte, as `underfoot learn --seconds 20` on that bag; !forget
   and two bad commands are answered on ~events; the health report counts them.

Usage: /usr/bin/python3 tests/cli/ros_test.py <path-to-underfoot> <repository root>
Exit 77 (skip) without ../shared/data/borealtc_husky or without ROS (roscore, rosbag, rospy).
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

if len(sys.argv) != 3:
    print(__doc__, file=sys.stderr)
    sys.exit(2)
U, ROOT = os.path.realpath(sys.argv[1]), os.path.realpath(sys.argv[2])
DATA = os.path.join(ROOT, '..', 'shared', 'data', 'borealtc_husky')
PY = '/usr/bin/python3'
if not os.path.isdir(DATA):
    print(f'SKIP: {DATA} is missing (CI puts ../shared beside the clone)')
    sys.exit(77)
if not shutil.which('roscore') or not shutil.which('rosbag'):
    print('SKIP: roscore / rosbag are not installed (scripts/install_deps.sh)')
    sys.exit(77)
if b'no ROS support' in subprocess.run([U, 'ros', '-m', '/dev/null'], capture_output=True).stderr:
    print('SKIP: this underfoot was built without ROS')
    sys.exit(77)

W = tempfile.mkdtemp(prefix='underfoot_ros_')
CLASSES = ['ASPHALT', 'FLOORING', 'ICE', 'SANDY_LOAM', 'SNOW']
WHEEL = ['effort.left=curL', 'effort.right=curR', 'velocity.left=velL', 'velocity.right=velR']
IMU = ['angular_velocity.x=wx', 'angular_velocity.y=wy', 'angular_velocity.z=wz', 'linear_acceleration.x=ax',
       'linear_acceleration.y=ay', 'linear_acceleration.z=az']
procs = []


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


PORT = free_port()
ENV = dict(os.environ, ROS_MASTER_URI=f'http://127.0.0.1:{PORT}', ROS_HOSTNAME='127.0.0.1',
           ROS_HOME=os.path.join(W, 'ros_home'), ROS_LOG_DIR=os.path.join(W, 'ros_log'))


def run(*args, ok=True):
    r = subprocess.run([U, '-q', *args], cwd=W, capture_output=True, text=True, env=ENV)
    if ok and r.returncode != 0:
        sys.exit(f'FAIL: underfoot {" ".join(args)} exited {r.returncode}\n{r.stdout}\n{r.stderr}')
    return r


def start(args, log):
    p = subprocess.Popen(args, cwd=W, env=ENV, stdout=open(os.path.join(W, log + '.out'), 'w'),
                         stderr=open(os.path.join(W, log + '.err'), 'w'), start_new_session=True)
    procs.append(p)
    return p


def stop(p, sig=signal.SIGINT, timeout=20):
    if p.poll() is None:
        os.killpg(p.pid, sig)
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def wait_for(what, check, timeout=60):
    end = time.time() + timeout
    while time.time() < end:
        if check():
            return
        time.sleep(0.2)
    logs = ''.join(f'\n--- {f}:\n{read(f)[-2000:]}' for f in sorted(os.listdir(W)) if f.endswith(('.err', '.out')))
    sys.exit(f'FAIL: timed out waiting for {what}{logs}')


def read(name):
    path = os.path.join(W, name)
    return open(path).read() if os.path.exists(path) else ''


def roscore():
    p = start(['roscore', '-p', str(PORT)], f'roscore_{len(procs)}')
    wait_for('the roscore', lambda: subprocess.run(['rostopic', 'list'], env=ENV, capture_output=True).returncode == 0)
    return p


LISTENER = r'''
import json, sys, rospy
from std_msgs.msg import String
rospy.init_node('listener', anonymous=True)
out = open(sys.argv[1], 'a')
counts = open(sys.argv[2], 'a')
def on_json(m):
    out.write(m.data + '\n'); out.flush()
def on_terrain(m):
    counts.write(m._connection_header['type'] + '\n'); counts.flush()
rospy.Subscriber('/underfoot/terrain_json', String, on_json, queue_size=100000)
rospy.Subscriber('/underfoot/terrain', rospy.AnyMsg, on_terrain, queue_size=100000)
rospy.spin()
'''


def listener(tag):
    script = os.path.join(W, 'listener.py')
    open(script, 'w').write(LISTENER)
    p = start([PY, script, os.path.join(W, 'published.jsonl'), os.path.join(W, 'terrain_types.txt')], 'listener_' + tag)
    # Subscribed once the node has a connection to it on both topics (registered at the master is
    # not enough: a message published before the connection is up is not delivered).
    def connected():
        info = subprocess.run(['rosnode', 'info', '/underfoot'], env=ENV, capture_output=True, text=True).stdout
        return sum('to: /listener' in l for l in info.splitlines()) >= 2
    wait_for('the listener', connected)
    return p


def windows(lines):
    keep = ('window', 'time_s', 'start_s', 'view', 'label', 'probabilities', 'smoothed_label', 'smoothed', 'p_value',
            'unknown')
    return [{k: j[k] for k in keep if k in j} for j in (json.loads(l) for l in lines) if 'window' in j]


try:
    # 1. Bags and twins of 3 runs (with IMU) per terrain.
    runs = []
    for c in CLASSES:
        ids = sorted(f[4:-4] for f in os.listdir(os.path.join(DATA, c)) if f.startswith('imu_'))[:3]
        for i in ids:
            os.makedirs(os.path.join(W, 'bags', c), exist_ok=True)
            pro, imu = os.path.join(DATA, c, f'pro_{i}.csv'), os.path.join(DATA, c, f'imu_{i}.csv')
            subprocess.run([PY, os.path.join(ROOT, 'scripts', 'csv_to_bag.py'), '--out',
                            os.path.join(W, 'bags', c, f'{i}.bag'), '--csv-twin', os.path.join(W, 'twin', c),
                            '--time-offset', '1', '--stream', pro, '/wheels', 'sensor_msgs/JointState', *WHEEL,
                            '--stream', imu, '/imu', 'sensor_msgs/Imu', *IMU], check=True, capture_output=True)
            os.makedirs(os.path.join(W, 'csv', c), exist_ok=True)
            for f in (pro, imu):
                os.symlink(f, os.path.join(W, 'csv', c, os.path.basename(f)))
            runs.append((c, i))
    print(f'{len(runs)} runs converted to bags')

    # 2. evaluate: bags = twins exactly; the original CSV beside.
    bag_recipe = os.path.join(ROOT, 'tests', 'cli', 'ros', 'borealtc_bag.toml')
    twin_recipe = os.path.join(ROOT, 'tests', 'cli', 'ros', 'borealtc_twin.toml')
    csv_recipe = os.path.join(W, 'borealtc_csv.toml')
    open(csv_recipe, 'w').write(open(twin_recipe).read().replace('time_unit = "ns"', 'time_unit = "s"'))
    run('evaluate', '--recipe', bag_recipe, '--data', 'bags', '--json', 'bag.json')
    run('evaluate', '--recipe', twin_recipe, '--data', 'twin', '--json', 'twin.json')
    run('evaluate', '--recipe', csv_recipe, '--data', 'csv', '--json', 'csv.json')

    def figures(path):
        j = json.load(open(os.path.join(W, path)))

        def strip(x):
            if isinstance(x, dict):
                return {k: strip(v) for k, v in x.items() if k not in ('timing', 'fit_seconds', 'recipe', 'data')}
            if isinstance(x, list):
                return [strip(v) for v in x]
            return x
        return strip(j)
    bag, twin, csv = figures('bag.json'), figures('twin.json'), figures('csv.json')
    assert bag == twin, 'evaluate on the bags differs from their CSV twins'
    a = bag['views']['full']['protocols']
    acc = {p: a[p]['accuracy'] for p in a}
    c_acc = {p: csv['views']['full']['protocols'][p]['accuracy'] for p in a}
    print(f'evaluate, full view: bags = twins exactly {acc}; original CSV (times not rounded to 1 ns) {c_acc}')
    assert all(abs(acc[p] - c_acc[p]) < 0.02 for p in acc), (acc, c_acc)

    # 3. The node on two runs, a roscore restart between them.
    run('train', '--recipe', bag_recipe, '--data', 'bags', '-o', 'model.json')
    core = roscore()
    # The IMU is played on another topic than the recipe's: the ROS parameter ~imu_topic must win (without
    # it the node would see no IMU and classify with the wheel-only view, and differ from stream).
    node = start([U, 'ros', '-m', 'model.json', '--health', 'health.json', '_imu_topic:=/sensors/imu'], 'node')
    wait_for('the node', lambda: 'publishing' in read('node.err'))
    lis = listener('a')
    played = [runs[0], runs[-1]]
    expected = []
    for k, (c, i) in enumerate(played):
        if k == 1:
            stop(lis)
            stop(core)
            wait_for('the node to notice the master gone', lambda: 'master is gone' in read('node.err'))
            core = roscore()
            wait_for('the node to register again', lambda: 'registered again' in read('node.err'))
            lis = listener('b')
        # underfoot stream on the same samples: the twin with its nanosecond times as seconds.
        lines = {}
        for name in (f'pro_{i}', f'imu_{i}'):
            rows = open(os.path.join(W, 'twin', c, name + '.csv')).read().splitlines()
            body = [','.join([repr(float(int(r.split(',')[0])) * 1e-9)] + r.split(',')[1:]) for r in rows[1:]]
            lines[name] = os.path.join(W, f'{name}_{c}_s.csv')
            open(lines[name], 'w').write('\n'.join([rows[0]] + body) + '\n')
        s = run('stream', '-m', 'model.json', '-i', f'wheel={lines[f"pro_{i}"]}', '-i', f'imu={lines[f"imu_{i}"]}')
        expected += windows(s.stdout.splitlines())
        subprocess.run(['rosbag', 'play', '-q', '-r', '4', os.path.join(W, 'bags', c, f'{i}.bag'),
                        '/imu:=/sensors/imu'], env=ENV, check=True, capture_output=True)
        # Live, a run's last windows wait for samples that never come (the optional IMU ended before
        # the wheels: the node cannot know it will not come back); `stream` completes them at the end
        # of its files, the node when the next run restarts the clock or when it stops. So: at most
        # 5 windows (0.5 s) short, until the count stops growing.
        n = len(expected)
        count = lambda: len(windows(read('published.jsonl').splitlines()))
        wait_for(f'{n - 5} windows from the node', lambda: count() >= n - 5, 30)
        last, still = count(), time.time()
        while time.time() - still < 2:
            time.sleep(0.2)
            if count() != last:
                last, still = count(), time.time()

    # 4. Out-of-order stamps are dropped and counted.
    ooo = os.path.join(W, 'out_of_order.py')
    open(ooo, 'w').write(r'''
import rospy
from sensor_msgs.msg import JointState
rospy.init_node('late', anonymous=True)
pub = rospy.Publisher('/wheels', JointState, queue_size=100)
while pub.get_num_connections() == 0:
    rospy.sleep(0.05)
import sys
end = float(sys.argv[1])
for k in range(5):
    m = JointState(name=['left', 'right'], velocity=[0.1, 0.1], effort=[1.0, 1.0])
    m.header.stamp = rospy.Time.from_sec(end - 1.0 - 0.1 * k)  # before the last wheel sample, going back
    pub.publish(m)
rospy.sleep(1.0)
''')
    last_wheel = float(open(lines[f'pro_{played[-1][1]}']).read().splitlines()[-1].split(',')[0])
    subprocess.run([PY, ooo, repr(last_wheel)], env=ENV, check=True, capture_output=True, timeout=60)
    stop(node)
    wait_for(f'{n} windows from the node', lambda: len(windows(read('published.jsonl').splitlines())) >= n, 30)
    got = windows(read('published.jsonl').splitlines())
    assert len(got) == len(expected), (len(got), len(expected))
    for w, (g, e) in enumerate(zip(got, expected)):
        assert g == e, f'window {w}: node {g} != stream {e}'
    published = read('published.jsonl').splitlines()
    assert any('"clock_reset"' in l for l in published), 'the second run did not restart the clock'
    types = read('terrain_types.txt').split()
    assert len(types) == len(got) and set(types) == {'underfoot/Terrain'}, (len(types), set(types))
    print(f'node = stream on {len(got)} windows of {played}, across a roscore restart')

    health = json.load(open(os.path.join(W, 'health.json')))
    wheel = next(s for s in health['streams'] if s['name'] == 'wheel')
    assert wheel['dropped_not_increasing'] == 5, wheel
    assert health['windows_published'] == len(got) and health['master_restarts'] == 1, health
    imu = next(s for s in health['streams'] if s['name'] == 'imu')
    assert imu['topic'] == '/sensors/imu' and imu['accepted'] > 0, imu
    lat = health['latency_us']
    print(f"node: {health['windows_published']} windows, latency receipt -> publication median {lat['median']:.0f} us, "
          f"p99 {lat['p99']:.0f} us; CPU {health['cpu_s']:.2f} s over {health['wall_s']:.1f} s "
          f"({100 * health['cpu_share']:.1f} %); dropped out of order: {wheel['dropped_not_increasing']}")

    # 5. A type the node does not read stops it, naming the topic and the type.
    bad = start([U, 'ros', '-m', 'model.json', '--name', 'bad', '--topic', 'wheel=/chatter'], 'bad')
    wait_for('the second node', lambda: 'publishing' in read('bad.err'))
    subprocess.run(['rostopic', 'pub', '-1', '/chatter', 'std_msgs/String', 'data: hello'], env=ENV, check=True,
                   capture_output=True, timeout=60)
    bad.wait(30)
    err = read('bad.err')
    assert bad.returncode == 1 and 'topic /chatter: messages of type std_msgs/String are not read' in err, err

    # 7. Learning live through ~control, answered on ~events.
    learner = start([U, 'ros', '-m', 'model.json', '--name', 'learner', '--model-out', 'learned_live.json',
                     '--health', 'learner_health.json'], 'learner')
    wait_for('the learner node', lambda: 'publishing' in read('learner.err'))
    events_py = os.path.join(W, 'events.py')
    open(events_py, 'w').write(r'''
import sys, rospy
from std_msgs.msg import String
rospy.init_node('events', anonymous=True)
out = open(sys.argv[1], 'a')
def on_event(m):
    out.write(m.data + '\n'); out.flush()
rospy.Subscriber('/learner/events', String, on_event, queue_size=1000)
rospy.spin()
''')
    control_py = os.path.join(W, 'control.py')
    open(control_py, 'w').write(r'''
import sys, rospy
from std_msgs.msg import String
rospy.init_node('control', anonymous=True)
pub = rospy.Publisher('/learner/control', String, queue_size=100)
while pub.get_num_connections() == 0:
    rospy.sleep(0.05)
for line in sys.argv[1:]:
    pub.publish(String(data=line))
    rospy.sleep(0.2)
rospy.sleep(0.5)
''')
    start([PY, events_py, os.path.join(W, 'events.jsonl')], 'events')
    wait_for('the events listener', lambda: 'to: /events' in subprocess.run(
        ['rosnode', 'info', '/learner'], env=ENV, capture_output=True, text=True).stdout)
    events = lambda: [json.loads(l) for l in read('events.jsonl').splitlines()]
    # Without the '!': YAML would read an unquoted `data: !learn` as a tag, so the node adds it.
    subprocess.run([PY, control_py, 'learn SNOW_AGAIN 20'], env=ENV, check=True, capture_output=True, timeout=60)
    wait_for('the learning event', lambda: any(e['event'] == 'learning' for e in events()))
    snow = next(i for c, i in reversed(runs) if c == 'SNOW')
    subprocess.run(['rosbag', 'play', '-q', '-r', '4', os.path.join(W, 'bags', 'SNOW', f'{snow}.bag')], env=ENV,
                   check=True, capture_output=True)
    wait_for('the learned event', lambda: any(e['event'] == 'learned' for e in events()))
    learned = next(e for e in events() if e['event'] == 'learned')
    run('learn', '-m', 'model.json', '--label', 'SNOW_AGAIN', '-i', 'bags/SNOW', '--run', snow, '--seconds', '20', '-o',
        'learned_batch.json')
    assert open(os.path.join(W, 'learned_live.json'), 'rb').read() == \
        open(os.path.join(W, 'learned_batch.json'), 'rb').read(), 'the node learned another model than learn --seconds 20'
    print(f"node: learn SNOW_AGAIN 20 on ~control = underfoot learn --seconds 20 on SNOW/{snow}.bag "
          f"({learned['windows']} windows), the same file")
    subprocess.run([PY, control_py, '!forget SNOW_AGAIN', '!learn-end', '!learn ASPHALT'], env=ENV, check=True,
                   capture_output=True, timeout=60)
    wait_for('three answers', lambda: len(events()) >= 5)
    stop(learner)
    ev = events()
    assert [e['event'] for e in ev] == ['learning', 'learned', 'forgot', 'error', 'error'], ev
    assert ev[2]['classes'] == 5 and 'nothing is being learned' in ev[3]['message'], ev
    assert ev[4]['command'] == '!learn ASPHALT', ev
    h = json.load(open(os.path.join(W, 'learner_health.json')))
    assert h['control_messages'] == 4 and h['learning']['learned'] == 1 and h['learning']['forgotten'] == 1 and \
        h['learning']['command_errors'] == 2 and len(h['learning']['classes']) == 5, h
    print('node: !forget and two bad commands answered on ~events, counted in the health report')
    print('PASS')
finally:
    for p in reversed(procs):
        stop(p, signal.SIGINT if p is procs[1] else signal.SIGKILL, 5)  # the node (procs[1]) writes its health
    if os.environ.get('UNDERFOOT_KEEP_TEST_DIR'):
        print(f'kept {W}')
    else:
        shutil.rmtree(W, ignore_errors=True)
