<scene version="3.0.0">
  <!-- A diffuse sphere on a floor under a 16 x 8 environment map with one bright texel,
       rotated: the bilinear lookup and its importance sampling. -->
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, 0.2, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
  </sensor>
  <emitter type="envmap">
    <string name="filename" value="sky.pfm"/>
    <float name="scale" value="0.5"/>
    <transform name="to_world"><rotate y="1" angle="30"/></transform>
  </emitter>
  <shape type="sphere">
    <point name="center" x="0" y="0.5" z="0"/>
    <float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="2"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.4"/></bsdf>
  </shape>
</scene>
