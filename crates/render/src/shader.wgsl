// Lambert shading per vertex: ambient + two directional lights (a key light from above the table
// and a weaker fill from the front, as LIBERO's two non-shadow lights). Per-vertex lighting is
// exact on flat faces (one normal per face) and keeps the fragment stage trivial, which is what a
// software rasteriser spends its time on. Colours are written without gamma encoding, as MuJoCo
// does.

struct Camera {
    // World to clip space (wgpu: depth in [0, 1]).
    view_proj: mat4x4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;

struct VertexIn {
    // World space: shapes are placed on the CPU, one draw call per camera.
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

const AMBIENT: f32 = 0.35;
const KEY_DIR: vec3<f32> = vec3<f32>(0.25, 0.15, 0.955);
const KEY: f32 = 0.55;
const FILL_DIR: vec3<f32> = vec3<f32>(0.8, -0.2, 0.566);
const FILL: f32 = 0.25;

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let n = normalize(v.normal);
    let light = AMBIENT
        + KEY * max(dot(n, normalize(KEY_DIR)), 0.0)
        + FILL * max(dot(n, normalize(FILL_DIR)), 0.0);
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(v.position, 1.0);
    out.color = clamp(v.color.rgb * light, vec3<f32>(0.0), vec3<f32>(1.0));
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}
