// Record overlay: per record (one instance) its validity ellipse in the record's
// tangent plane (semi-axes p_s1.w along `axis`, n_s2.w along n × axis), projected
// with the render camera, and a dot of constant screen size at its centre.
// Fragments behind the primary-hit surface are discarded. Records behind the camera
// or off the image, and ellipses that fit inside their dot, are collapsed to a point
// in the vertex shader, so they cost no rasterisation. The ellipse is drawn as its
// rim (style 1) or rim and a faint fill (style 2); style 0 draws dots only; style 3
// draws the rims only within a lens about the cursor. Records facing away from the
// eye (the far side of a wall the camera has moved behind) are not drawn.
struct Uniforms {
    eye: vec4<f32>,        // xyz, near distance
    right: vec4<f32>,      // xyz, tan(hfov/2)
    up: vec4<f32>,         // xyz, tan(vfov/2)
    fwd: vec4<f32>,        // xyz, disc style (0 dots only, 1 outline, 2 filled)
    image: vec4<f32>,      // image width, height (pixels), depth texture width, height
    img_rect: vec4<f32>,   // image origin relative to the viewport (px), px per image pixel (x, y)
    viewport: vec4<f32>,   // viewport size (px), viewport origin in the framebuffer (px)
    params: vec4<f32>,     // opacity, dot radius (px), picked instance (-1 none), depth test on (1/0)
    cursor: vec4<f32>,     // cursor relative to the viewport (px), lens radius (px; 0: none), unused
};

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var depth_tex: texture_2d<f32>;

struct Instance {
    @location(0) p_s1: vec4<f32>,
    @location(1) n_s2: vec4<f32>,
    @location(2) axis: vec4<f32>,
    @location(3) color: vec4<f32>,
};

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) world: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) @interpolate(flat) kind_radius: vec2<f32>,   // 0 disc / 1 dot, world major semi-axis
};

// Clip position of a world point: x, y through the camera and the image rectangle
// into the viewport, w = view depth so interpolation is perspective-correct.
fn clip_of(world: vec3<f32>) -> vec4<f32> {
    let d = world - u.eye.xyz;
    let z = dot(d, u.fwd.xyz);
    let cu = dot(d, u.right.xyz) / u.right.w;
    let cv = dot(d, u.up.xyz) / u.up.w;
    // raster * z
    let rx = 0.5 * (cu + z) * u.image.x;
    let ry = 0.5 * (z - cv) * u.image.y;
    let vx = u.img_rect.x * z + rx * u.img_rect.z;
    let vy = u.img_rect.y * z + ry * u.img_rect.w;
    return vec4<f32>(vx / u.viewport.x * 2.0 - z, z - vy / u.viewport.y * 2.0, 0.5 * (z - u.eye.w), z);
}

fn corner(i: u32) -> vec2<f32> {
    var c = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    return c[i];
}

// The dot: one triangle circumscribing the unit circle (3 vertices instead of a
// quad's 6: with 10⁵ records the vertex work, not the fill, is what a software
// rasteriser spends its time on).
fn dot_corner(i: u32) -> vec2<f32> {
    var c = array<vec2<f32>, 3>(vec2<f32>(0.0, 2.0), vec2<f32>(-1.7320508, -1.0), vec2<f32>(1.7320508, -1.0));
    return c[i];
}

// Outside the clip volume, all vertices alike: a primitive with no area.
const COLLAPSED: vec4<f32> = vec4<f32>(-2.0, -2.0, 0.0, 1.0);

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32, inst: Instance) -> VsOut {
    var out: VsOut;
    let p = inst.p_s1.xyz;
    let s1 = inst.p_s1.w;
    let s2 = inst.n_s2.w;
    let n = inst.n_s2.xyz;
    let t = inst.axis.xyz;
    let b = cross(n, t);
    // Vertices 0–2 draw the dot, 3–8 the ellipse's quad (drawn only in styles 1, 2).
    let is_dot = vi < 3u;
    let c = select(corner((vi + 3u) % 6u), dot_corner(vi % 3u), is_dot);
    out.uv = c;
    out.color = inst.color;
    out.world = p;
    out.kind_radius = vec2<f32>(f32(is_dot), max(s1, s2));
    if i32(ii) == i32(u.params.z) {
        out.color = vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
    // Culling from the centre: behind the near plane, or farther off the image than
    // the ellipse (or dot) reaches.
    let centre = clip_of(p);
    let z = centre.w;
    let dot_px = u.params.y;
    // Framebuffer pixels per world unit at depth z (image pixels × display scale).
    let px_per_world = u.image.y / (2.0 * u.up.w * max(z, 1e-30)) * max(u.img_rect.z, u.img_rect.w);
    let reach_px = max(s1, s2) * px_per_world;
    let fb = vec2<f32>((centre.x / z + 1.0) * 0.5 * u.viewport.x, (1.0 - centre.y / z) * 0.5 * u.viewport.y);
    let raster = (fb - u.img_rect.xy) / u.img_rect.zw;
    let margin = (reach_px + dot_px) / min(u.img_rect.z, u.img_rect.w) + 1.0;
    let off_image = raster.x < -margin || raster.y < -margin || raster.x > u.image.x + margin
        || raster.y > u.image.y + margin;
    let facing_away = dot(n, u.eye.xyz - p) <= 0.0;
    // Style 3: only ellipses that reach into the cursor's lens.
    let lens = u.cursor.z;
    let outside_lens = u.fwd.w > 2.5 && (lens <= 0.0 || length(fb - u.cursor.xy) > reach_px + lens);
    if z <= u.eye.w || off_image || facing_away || (!is_dot && outside_lens) {
        out.pos = COLLAPSED;
        return out;
    }
    if !is_dot {
        // No ellipse in style 0, nor where it fits inside the dot.
        if u.fwd.w < 0.5 || reach_px <= dot_px {
            out.pos = COLLAPSED;
            return out;
        }
        let world = p + c.x * s1 * t + c.y * s2 * b;
        out.pos = clip_of(world);
        out.world = world;
    } else {
        var clip = centre;
        clip.x += c.x * dot_px / u.viewport.x * 2.0 * clip.w;
        clip.y -= c.y * dot_px / u.viewport.y * 2.0 * clip.w;
        out.pos = clip;
    }
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let l = length(in.uv);
    // Derivatives first, in uniform control flow.
    let w = max(fwidth(l), 1e-4);
    // Outline style: the ellipse's interior, beyond its rim of about 1.5 pixels, is
    // discarded before any other work.
    let rim_only = u.fwd.w < 1.5 || u.fwd.w > 2.5;
    let interior = in.kind_radius.x < 0.5 && rim_only && 1.0 - l > 1.5 * w;
    if l > 1.0 || interior {
        discard;
    }
    // The raster position under this fragment: nothing is drawn outside the image.
    let v = in.pos.xy - u.viewport.zw;
    let raster = (v - u.img_rect.xy) / u.img_rect.zw;
    if raster.x < 0.0 || raster.y < 0.0 || raster.x >= u.image.x || raster.y >= u.image.y {
        discard;
    }
    if u.params.w > 0.5 {
        // The primary-hit distance of that pixel.
        let dims = vec2<i32>(u.image.zw);
        let ij = clamp(vec2<i32>(floor(raster)), vec2<i32>(0, 0), dims - vec2<i32>(1, 1));
        let depth = textureLoad(depth_tex, ij, 0).r;
        let dist = length(in.world - u.eye.xyz);
        // A disc lies in the tangent plane: on a flat surface its distance equals the
        // depth; tolerance proportional to the radius (curvature, neighbouring
        // pixels) plus a relative floor for precision.
        let tol = 0.15 * in.kind_radius.y + 2e-3 * dist;
        if dist > depth + tol {
            discard;
        }
    }
    var alpha: f32;
    if in.kind_radius.x > 0.5 {
        alpha = u.params.x;
    } else {
        let ring = 1.0 - smoothstep(0.0, 1.5 * w, 1.0 - l);
        if !rim_only {
            alpha = u.params.x * max(ring, 0.12);
        } else {
            alpha = u.params.x * ring;
        }
        if u.fwd.w > 2.5 {
            // Fade out over the outer 40 % of the lens.
            let r = length(v - u.cursor.xy);
            alpha *= 1.0 - smoothstep(0.6 * u.cursor.z, u.cursor.z, r);
        }
    }
    let a = clamp(alpha * in.color.a, 0.0, 1.0);
    return vec4<f32>(in.color.rgb * a, a);
}
