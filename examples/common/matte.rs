//! [`Matte`]: the windowed examples' material. Under a software renderer (lavapipe on this
//! project's 2-core CI machine) Bevy's `StandardMaterial` was most of a frame (butter: the
//! paused window drew 4.8 frames per second with it); this shader does a fixed sun, an
//! ambient and an optional highlight per pixel and nothing else.

use bevy::asset::uuid_handle;
use bevy::mesh::MeshVertexBufferLayoutRef;
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::render_resource::{
    AsBindGroup, RenderPipelineDescriptor, SpecializedMeshPipelineError,
};
use bevy::shader::ShaderRef;

const SHADER: Handle<Shader> = uuid_handle!("6f1d7c3e-2b8a-4e51-9a63-0c4d8e2f7b15");

/// Base colour (linear, times the mesh's vertex colours if it has them) and highlight.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct Matte {
    #[uniform(0)]
    pub colour: LinearRgba,
    /// x: highlight strength (0 for none), y: its exponent.
    #[uniform(1)]
    pub gloss: Vec4,
}

impl Matte {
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

impl Material for Matte {
    fn fragment_shader() -> ShaderRef {
        SHADER.into()
    }

    /// Both faces drawn: the honey bowl is an open shell seen from inside and out, and the
    /// fluid's reconstructed surface need not be wound one way.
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

/// Registers the material and its shader.
pub struct MattePlugin;

impl Plugin for MattePlugin {
    fn build(&self, app: &mut App) {
        app.world_mut()
            .resource_mut::<Assets<Shader>>()
            .insert(
                &SHADER,
                Shader::from_wgsl(include_str!("matte.wgsl"), "matte.wgsl"),
            )
            .expect("a fixed handle");
        app.add_plugins(MaterialPlugin::<Matte>::default());
    }
}
