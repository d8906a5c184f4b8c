//! [`FluidShading`]: the material the render plugin draws with. Under a software renderer
//! (lavapipe on a 2-core machine) Bevy's `StandardMaterial` was most of a frame (butter: the
//! paused window drew 4.8 frames per second with it); this shader does a fixed sun, an
//! ambient and a highlight per pixel and nothing else.

use bevy::asset::uuid_handle;
use bevy::mesh::MeshVertexBufferLayoutRef;
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::render_resource::{
    AsBindGroup, RenderPipelineDescriptor, SpecializedMeshPipelineError,
};
use bevy::shader::ShaderRef;

const SHADER: Handle<Shader> = uuid_handle!("6f1d7c3e-2b8a-4e51-9a63-0c4d8e2f7b15");

/// Base colour (linear; times the mesh's vertex colours if it has them) and a highlight whose
/// strength is scaled by the vertex colour's alpha. Both faces are drawn and lit.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct FluidShading {
    /// Base colour (linear RGB).
    #[uniform(0)]
    pub colour: LinearRgba,
    /// x: highlight strength (0 for none), y: its Blinn-Phong exponent.
    #[uniform(1)]
    pub gloss: Vec4,
}

impl FluidShading {
    /// A matte surface of colour `c`.
    pub fn new(c: Color) -> Self {
        Self {
            colour: c.to_linear(),
            gloss: Vec4::ZERO,
        }
    }

    /// With a highlight of `strength` and `exponent`.
    pub fn glossy(mut self, strength: f32, exponent: f32) -> Self {
        self.gloss = Vec4::new(strength, exponent, 0.0, 0.0);
        self
    }
}

impl Material for FluidShading {
    fn fragment_shader() -> ShaderRef {
        SHADER.into()
    }

    /// Both faces drawn: an open shell (a bowl) is seen from inside and out, and a
    /// reconstructed surface need not be wound one way.
    fn specialize(
        _pipeline: &MaterialPipeline,
        descriptor: &mut RenderPipelineDescriptor,
        _layout: &MeshVertexBufferLayoutRef,
        _key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        descriptor.primitive.cull_mode = None;
        Ok(())
    }
}

/// Registers [`FluidShading`] and its shader (added by [`super::SphRenderPlugin`]; add it
/// alone to use the material for other meshes).
pub struct FluidShadingPlugin;

impl Plugin for FluidShadingPlugin {
    fn build(&self, app: &mut App) {
        if app.is_plugin_added::<MaterialPlugin<FluidShading>>() {
            return;
        }
        let Some(mut shaders) = app.world_mut().get_resource_mut::<Assets<Shader>>() else {
            error!(
                "bevy_viscous_sph: SphRenderPlugin needs Bevy's renderer (add it after DefaultPlugins): the fluid is not drawn"
            );
            return;
        };
        if let Err(e) = shaders.insert(
            &SHADER,
            Shader::from_wgsl(include_str!("matte.wgsl"), "matte.wgsl"),
        ) {
            error!("bevy_viscous_sph: the fluid's shader could not be registered: {e}");
            return;
        }
        app.add_plugins(MaterialPlugin::<FluidShading>::default());
    }
}
