<scene version="3.0.0">
    <!-- Mitsuba's blendbsdf with a textured weight: a floor blending a diffuse and a rough
         gold BSDF under a checkerboard weight, and a sphere blending a rough conductor
         and a diffuse BSDF the other way round. Written for Weld's tests
         (tests/bsdf_plugins.rs): a back wall and a small ceiling light, 32 x 32 pixels. -->
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, 0.6, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="blendbsdf">
            <texture name="weight" type="checkerboard">
                <rgb name="color0" value="0.1"/><rgb name="color1" value="0.9"/>
                <transform name="to_uv"><scale value="4"/></transform>
            </texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
            <bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.2"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><translate value="0, 0, -1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="90"/><translate value="0, 2.5, 0"/></transform>
        <emitter type="area"><rgb name="radiance" value="12, 11, 10"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.3, 0.6, 0"/><float name="radius" value="0.55"/>
        <bsdf type="blendbsdf">
            <texture name="weight" type="checkerboard">
                <rgb name="color0" value="0.2"/><rgb name="color1" value="0.8"/>
                <transform name="to_uv"><scale value="6"/></transform>
            </texture>
            <bsdf type="roughconductor"><string name="material" value="Cu"/><string name="distribution" value="ggx"/><float name="alpha" value="0.1"/></bsdf>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.6, 0.3"/></bsdf>
        </bsdf>
    </shape>
</scene>
