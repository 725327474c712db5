"""ament_python / pip build of lidartune_ros."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'lidartune_ros'
HERE = Path(__file__).parent


def _version() -> str:
    for line in (HERE / PACKAGE / '__init__.py').read_text().splitlines():
        if line.startswith('__version__'):
            return line.split("'")[1]
    raise RuntimeError('no __version__ in lidartune_ros/__init__.py')


setup(
    name=PACKAGE,
    version=_version(),
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['report/templates/*.html']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(str(p) for p in Path('config').glob('*.*'))),
        (f'share/{PACKAGE}/config/spaces',
         sorted(str(p) for p in Path('config/spaces').glob('*.yaml'))),
        (f'share/{PACKAGE}/config/targets',
         sorted(str(p) for p in Path('config/targets').glob('*.yaml'))),
        (f'share/{PACKAGE}/launch', sorted(str(p) for p in Path('launch').glob('*.launch.py'))),
        (f'share/{PACKAGE}/rviz', ['rviz/lidartune.rviz']),
    ],
    python_requires='>=3.10',
    install_requires=[
        'numpy>=1.24',
        'pyyaml>=6',
        'jinja2>=3.1',
        'optuna>=4',
        'rosbags>=0.11,<0.12',
        'evo>=1.30',
        'kiss-icp>=1.2',
        'genz-icp>=0.3',
        'rko-lio>=0.4',
        'genz-lio>=0.1',
        'small_gicp>=1.0',
        'ros-jazzy-rclpy',
        'ros-jazzy-common-interfaces',
        'ros-jazzy-rmw-fastrtps-cpp',
        'ros-jazzy-std-srvs',
    ],
    extras_require={'pipelines': ['evalio>=0.6,<0.7'],  # evalio_node: ~40 s, ~400 MB more
                    'gp': ['torch>=2']},  # sampler gp (Optuna's GPSampler): ~1 min, 5.4 GB
    zip_safe=True,
    description='Black-box hyper-parameter tuning of LiDAR odometry nodes',
    license='MIT',
    entry_points={
        'console_scripts': [
            'lidartune = lidartune_ros.cli:main',
            'tuner = lidartune_ros.cli:tuner_main',
            'kiss_icp_node = lidartune_ros.ros.nodes.kiss_icp:main',
            'genz_icp_node = lidartune_ros.ros.nodes.genz_icp:main',
            'rko_lio_node = lidartune_ros.ros.nodes.rko_lio:main',
            'genz_lio_node = lidartune_ros.ros.nodes.genz_lio:main',
            'evalio_node = lidartune_ros.ros.nodes.evalio:main',
        ],
    },
)
