// Cartoon figures: capsule meshes with banded (toon) light and a dark outline drawn as an
// inverted hull (the back faces pushed out along their normals), plus plain lines for the grid.

struct Uniforms {
    clip_from_world: mat4x4<f32>,
    // xyz: direction towards the light, w unused.
    light: vec4<f32>,
    // x: outline width in world units; y: 1 when the target is plain (not sRGB) storage, so the
    // shader must sRGB-encode what it writes (GL, which cannot view a texture as sRGB).
    outline: vec4<f32>,
    outline_color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

// The colour written to the target: linear, or sRGB-encoded for a plain target.
fn output(c: vec4<f32>) -> vec4<f32> {
    if u.outline.y < 0.5 {
        return c;
    }
    let v = clamp(c.rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    let low = v * 12.92;
    let high = 1.055 * pow(v, vec3<f32>(1.0 / 2.4)) - 0.055;
    return vec4<f32>(select(high, low, v <= vec3<f32>(0.0031308)), c.a);
}

struct MeshIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_toon(v: MeshIn) -> MeshOut {
    var out: MeshOut;
    out.clip = u.clip_from_world * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

@fragment
fn fs_toon(in: MeshOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let lambert = max(dot(n, normalize(u.light.xyz)), 0.0);
    // Three flat bands instead of a smooth ramp: the cartoon look.
    var band = 0.55;
    if lambert > 0.6 {
        band = 1.0;
    } else if lambert > 0.2 {
        band = 0.8;
    }
    return output(vec4<f32>(in.color.rgb * band, in.color.a));
}

@vertex
fn vs_outline(v: MeshIn) -> MeshOut {
    var out: MeshOut;
    let pushed = v.position + normalize(v.normal) * u.outline.x;
    out.clip = u.clip_from_world * vec4<f32>(pushed, 1.0);
    out.normal = v.normal;
    out.color = u.outline_color;
    return out;
}

@fragment
fn fs_outline(in: MeshOut) -> @location(0) vec4<f32> {
    return output(u.outline_color);
}

struct LineIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_line(v: LineIn) -> LineOut {
    var out: LineOut;
    out.clip = u.clip_from_world * vec4<f32>(v.position, 1.0);
    out.color = v.color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return output(in.color);
}
