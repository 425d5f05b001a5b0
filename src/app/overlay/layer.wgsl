// Record overlay, second step: the layer the records were drawn into (premultiplied
// colour over transparent black, the viewport's size) composited over the frame in
// one quad over the image, with the same premultiplied blend, so the result is the
// records drawn straight onto the frame (the over operator is associative).
struct Layer {
    rect: vec4<f32>,     // the quad in the viewport's clip space: min x, min y, max x, max y
    origin: vec4<f32>,   // the viewport's origin in the framebuffer (px), unused, unused
};

@group(0) @binding(0) var<uniform> l: Layer;
@group(0) @binding(1) var layer_tex: texture_2d<f32>;

@vertex
fn vs_layer(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    var c = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0),
    );
    let t = c[vi];
    return vec4<f32>(mix(l.rect.xy, l.rect.zw, t), 0.0, 1.0);
}

@fragment
fn fs_layer(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let dims = vec2<i32>(textureDimensions(layer_tex));
    let ij = clamp(vec2<i32>(floor(pos.xy - l.origin.xy)), vec2<i32>(0, 0), dims - vec2<i32>(1, 1));
    let c = textureLoad(layer_tex, ij, 0);
    if c.a <= 0.0 {
        discard;
    }
    return c;
}
