// Surface shader of the shellpca viewer.
// Vertex layout: position, normal, colour (linear RGB), barycentric (see
// mesh.rs, GpuVertex). Lighting: a headlight slightly above and left of
// the eye in view space (Lambert + Blinn-Phong), two-sided; optional
// wireframe drawn where a barycentric coordinate is within ~1 px of 0.

struct Uniforms {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // x: wireframe on/off, y: output gamma exponent
    params: vec4<f32>,
    // x: ambient level
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) colour: vec3<f32>,
    @location(2) bary: vec3<f32>,
};

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) bary: vec3<f32>,
) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(position, 1.0);
    out.normal = (u.view * vec4<f32>(normal, 0.0)).xyz;
    out.colour = colour;
    out.bary = bary;
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = in.normal;
    let len = length(n);
    if (len > 1e-12) {
        n = n / len;
    } else {
        n = vec3<f32>(0.0, 0.0, 1.0);
    }
    if (!front) {
        n = -n;
    }
    let l = normalize(vec3<f32>(-0.3, 0.45, 1.0));
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + vec3<f32>(0.0, 0.0, 1.0));
    let specular = 0.18 * pow(max(dot(n, h), 0.0), 40.0);
    let ambient = u.light.x;
    var c = in.colour * (ambient + (1.0 - ambient) * diffuse) + vec3<f32>(specular);
    if (u.params.x > 0.5) {
        let d = fwidth(in.bary);
        let a = smoothstep(vec3<f32>(0.0), 1.5 * d, in.bary);
        let edge = 1.0 - min(min(a.x, a.y), a.z);
        c = mix(c, vec3<f32>(0.08, 0.08, 0.1), 0.85 * edge);
    }
    c = pow(clamp(c, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(u.params.y));
    return vec4<f32>(c, 1.0);
}
