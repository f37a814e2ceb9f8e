<scene version="3.0.0">
  <!-- Mitsuba 3's exact BSDFs (bsdf/exact.rs): a smooth plastic, a nonlinear rough
       plastic, a gold conductor and glass with a specular_transmittance, on a diffuse
       floor under a constant environment and a point light. -->
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world">
      <lookat origin="0, 2.5, 6" target="0, 0.4, 0" up="0, 1, 0"/>
    </transform>
    <film type="hdrfilm">
      <integer name="width" value="48"/>
      <integer name="height" value="32"/>
    </film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.6, 0.7, 0.8"/></emitter>
  <emitter type="point">
    <point name="position" x="1" y="4" z="2"/>
    <rgb name="intensity" value="12, 11, 10"/>
  </emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.45, 0.4"/></bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="-1.8" y="0.6" z="0"/><float name="radius" value="0.6"/>
    <bsdf type="plastic">
      <rgb name="diffuse_reflectance" value="0.1, 0.3, 0.8"/>
      <float name="int_ior" value="1.5"/>
    </bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="-0.6" y="0.6" z="0"/><float name="radius" value="0.6"/>
    <bsdf type="roughplastic">
      <string name="distribution" value="ggx"/>
      <float name="alpha" value="0.25"/>
      <rgb name="diffuse_reflectance" value="0.8, 0.3, 0.1"/>
      <boolean name="nonlinear" value="true"/>
    </bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="0.6" y="0.6" z="0"/><float name="radius" value="0.6"/>
    <bsdf type="conductor"><string name="material" value="Au"/></bsdf>
  </shape>
  <shape type="sphere">
    <point name="center" x="1.8" y="0.6" z="0"/><float name="radius" value="0.6"/>
    <bsdf type="dielectric">
      <rgb name="specular_transmittance" value="0.9, 0.6, 0.3"/>
    </bsdf>
  </shape>
</scene>
