"""Videos of G1 motion with its speech: the robot asset's meshes rendered offscreen with MuJoCo (EGL, else OSMesa;
the stick figure when no OpenGL context can be made), a follow camera, the spoken word as a caption, and H.264/AAC
``.mp4`` files from the ffmpeg that ``imageio-ffmpeg`` bundles."""

from beat2g1.render.camera import CameraConfig, look_at_points
from beat2g1.render.captions import words_at_frames
from beat2g1.render.encode import EncoderConfig, RenderError, VideoEncoder, fit_audio
from beat2g1.render.gl import GL_ENV_VAR, GLChoice, backend_order, choose_backend
from beat2g1.render.renderer import MeshRenderer, StickRenderer, open_renderer
from beat2g1.render.scene import SceneConfig, scene_model
from beat2g1.render.video import RENDER_VERSION, Panel, RenderConfig, RenderedVideo, render_video

__all__ = [
    "GL_ENV_VAR", "RENDER_VERSION", "CameraConfig", "EncoderConfig", "GLChoice", "MeshRenderer", "Panel",
    "RenderConfig", "RenderError", "RenderedVideo", "SceneConfig", "StickRenderer", "VideoEncoder", "backend_order",
    "choose_backend", "fit_audio", "look_at_points", "open_renderer", "render_video", "scene_model",
    "words_at_frames",
]
