"""hexfft_interfaces.config: where configuration files are found, and ConfigError's messages."""

import pathlib

import pytest

from hexfft_interfaces.config import (
    CONFIG_DIR_ENV,
    CONFIG_OWNERS,
    ConfigError,
    config_path,
    load_yaml,
    node_parameters,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def no_env_dir(monkeypatch):
    monkeypatch.delenv(CONFIG_DIR_ENV, raising=False)


def _fake_prefix(root, package, filename, text='answer: 42\n'):
    """An install prefix as colcon lays it out: the ament resource marker of ``package`` and
    ``share/<package>/config/<filename>``."""
    marker = root / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text('')
    path = root / 'share' / package / 'config' / filename
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_every_file_of_config_has_an_owner():
    assert set(CONFIG_OWNERS) == {path.name for path in (ROOT / 'config').glob('*.yaml')}
    assert set(CONFIG_OWNERS.values()) == {'hexfft_cpg', 'hexfft_perception', 'hexfft_bringup'}


@pytest.mark.parametrize('filename', sorted(CONFIG_OWNERS))
def test_found_in_the_checkout(filename, no_env_dir):
    assert config_path(filename) == ROOT / 'config' / filename


def test_environment_directory_comes_first(tmp_path, monkeypatch):
    (tmp_path / 'cpg.yaml').write_text('{}\n')
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path))
    assert config_path('cpg.yaml') == tmp_path / 'cpg.yaml'
    # A file the directory lacks falls through to the checkout.
    assert config_path('hexa.yaml') == ROOT / 'config' / 'hexa.yaml'


def test_found_in_the_installed_share_of_its_owner(tmp_path, monkeypatch, no_env_dir):
    installed = _fake_prefix(tmp_path, 'hexfft_cpg', 'cpg.yaml')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert config_path('cpg.yaml', search_source_tree=False) == installed
    assert load_yaml(config_path('cpg.yaml', search_source_tree=False)) == {'answer': 42}
    # The source tree still wins when it is searched.
    assert config_path('cpg.yaml') == ROOT / 'config' / 'cpg.yaml'


def test_installed_lookup_asks_the_owner_only(tmp_path, monkeypatch, no_env_dir):
    # world.yaml belongs to hexfft_bringup: a copy in hexfft_cpg's share is not it.
    stray = _fake_prefix(tmp_path, 'hexfft_cpg', 'world.yaml')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    with pytest.raises(ConfigError, match='no installed hexfft_bringup package'):
        config_path('world.yaml', search_source_tree=False)
    owned = _fake_prefix(tmp_path, 'hexfft_bringup', 'world.yaml')
    assert config_path('world.yaml', search_source_tree=False) == owned != stray


def test_missing_file_names_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path))
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'prefix'))
    _fake_prefix(tmp_path / 'prefix', 'hexfft_perception', 'other.yaml')
    with pytest.raises(ConfigError) as info:
        config_path('camera.yaml', search_source_tree=False)
    message = str(info.value)
    assert '\n' not in message
    assert f'set {CONFIG_DIR_ENV}' in message
    assert str(tmp_path / 'camera.yaml') in message
    assert str(tmp_path / 'prefix' / 'share' / 'hexfft_perception' / 'config' /
               'camera.yaml') in message
    with pytest.raises(ConfigError, match='no installed package ships it'):
        config_path('nothing_like_it.yaml')


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


def test_load_yaml_errors_name_the_file(tmp_path):
    missing = tmp_path / 'missing.yaml'
    with pytest.raises(ConfigError, match=f'^{missing}: cannot read: No such file'):
        load_yaml(missing)
    broken = tmp_path / 'broken.yaml'
    broken.write_text('cpg_node:\n  ros__parameters: {a: 1\n')
    with pytest.raises(ConfigError) as info:
        load_yaml(broken)
    assert str(info.value).startswith(f'{broken}: not valid YAML at line ')
    assert '\n' not in str(info.value)
    listing = tmp_path / 'list.yaml'
    listing.write_text('- 1\n- 2\n')
    with pytest.raises(ConfigError, match=f'^{listing}: expected a YAML mapping at top level, '
                                          'got list$'):
        load_yaml(listing)
    empty = tmp_path / 'empty.yaml'
    empty.write_text('')
    assert load_yaml(empty) == {}


def test_node_parameters(tmp_path):
    path = tmp_path / 'node.yaml'
    path.write_text('cpg_node:\n  ros__parameters:\n    rate_hz: 100.0\n'
                    '/other_node:\n  ros__parameters: {x: 1}\n')
    assert node_parameters(path, 'cpg_node') == {'rate_hz': 100.0}
    assert node_parameters(path, 'other_node') == {'x': 1}
    with pytest.raises(ConfigError, match=f'^{path}: no "gait_manager: ros__parameters:"'):
        node_parameters(path, 'gait_manager')
