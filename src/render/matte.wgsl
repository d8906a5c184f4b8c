// FluidShading (see matte.rs): base colour times vertex colour, lit by one fixed sun (Lambert)
// and a sky-to-ground ambient, with a Blinn-Phong highlight whose strength is scaled by the
// vertex colour's alpha (a vertex's gloss: the fluid's look carries it per particle). No
// textures, no light loops, no in-shader tonemapping: under a software renderer Bevy's
// StandardMaterial cost several times more per pixel.
#import bevy_pbr::forward_io::VertexOutput
#import bevy_pbr::mesh_view_bindings::view

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> colour: vec4<f32>;
// x: highlight strength, y: highlight exponent.
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var<uniform> gloss: vec4<f32>;

@fragment
fn fragment(in: VertexOutput) -> @location(0) vec4<f32> {
    var base = colour;
    var shine = gloss.x;
#ifdef VERTEX_COLORS
    base = vec4<f32>(base.rgb * in.color.rgb, 1.0);
    shine = shine * in.color.a;
#endif
    let to_eye = normalize(view.world_position - in.world_position.xyz);
    var n = normalize(in.world_normal);
    // Double-sided: light the side that faces the viewer.
    if dot(n, to_eye) < 0.0 {
        n = -n;
    }
    let sun = normalize(vec3<f32>(0.35, 0.85, 0.45));
    let ambient = mix(0.16, 0.36, 0.5 + 0.5 * n.y);
    let diffuse = 0.7 * max(dot(n, sun), 0.0);
    let highlight = shine * pow(max(dot(n, normalize(sun + to_eye)), 0.0), gloss.y);
    return vec4<f32>(base.rgb * (ambient + diffuse) + vec3<f32>(highlight), 1.0);
}
