"""A pipeline under another node's parameter names (``Pipeline.renamed``): the same
pipeline, its bounds and checks under those names."""

from dataclasses import replace

from lidartune_ros.pipelines.genz_icp import PIPELINE, UPSTREAM_NAMES


def test_genz_icp_under_its_ros_nodes_names_builds_with_its_own():
    built = []
    flat = replace(PIPELINE, build=built.append).renamed(UPSTREAM_NAMES)
    assert sorted(flat.tunables) == sorted(UPSTREAM_NAMES.values())
    assert flat.tunables['voxel_size'] == PIPELINE.tunables['mapping.voxel_size']
    assert flat.tunables['initial_threshold'] == \
        PIPELINE.tunables['adaptive_threshold.initial_threshold']
    flat.build({**flat.defaults(), 'voxel_size': 0.8, 'initial_threshold': 1.5})
    assert built == [{**PIPELINE.defaults(), 'mapping.voxel_size': 0.8,
                      'adaptive_threshold.initial_threshold': 1.5}]


def test_a_renamed_pipeline_refuses_under_its_new_names():
    flat = PIPELINE.renamed(UPSTREAM_NAMES)
    values = {**flat.defaults(), 'min_range': 50.0, 'max_range': 10.0}
    assert flat.refusal(values) == 'min_range must be below max_range'
    assert flat.refusal(flat.defaults()) == ''
