<scene version="3.0.0">
    <!-- After Veach's MIS figure (thesis, Figure 9.2), written for Weld's tests and
         benchmarks: four glossy plates of decreasing roughness under four spherical lights
         of radii 0.03 .. 0.9 and equal power, plus a large dim one above. Our own file. -->
    <default name="spp" value="64"/>
    <default name="max_depth" value="10"/>
    <default name="width" value="320"/>
    <default name="height" value="200"/>
    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>
    <sensor type="perspective">
        <string name="fov_axis" value="x"/>
        <float name="fov" value="38"/>
        <transform name="to_world"><lookat origin="0, 2, 15" target="0, -1.5, 2.5" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/><integer name="height" value="$height"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world"><scale value="10"/><rotate x="1" angle="-90"/><translate value="0, -4, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.4, 0.4, 0.4"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="10"/><translate value="0, 0, -4"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.4, 0.4, 0.4"/></bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world"><scale x="4" y="0.5"/><rotate x="1" angle="-85"/><translate value="0, -3.4, 4.5"/></transform>
        <bsdf type="roughconductor"><string name="material" value="none"/><string name="distribution" value="beckmann"/><float name="alpha" value="0.2"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="4" y="0.5"/><rotate x="1" angle="-78"/><translate value="0, -2.9, 3.2"/></transform>
        <bsdf type="roughconductor"><string name="material" value="none"/><string name="distribution" value="beckmann"/><float name="alpha" value="0.08"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="4" y="0.5"/><rotate x="1" angle="-70"/><translate value="0, -2.3, 1.9"/></transform>
        <bsdf type="roughconductor"><string name="material" value="none"/><string name="distribution" value="beckmann"/><float name="alpha" value="0.03"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="4" y="0.5"/><rotate x="1" angle="-62"/><translate value="0, -1.6, 0.6"/></transform>
        <bsdf type="roughconductor"><string name="material" value="none"/><string name="distribution" value="beckmann"/><float name="alpha" value="0.01"/></bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" value="-3.75, 0, 0"/><float name="radius" value="0.03"/>
        <emitter type="area"><rgb name="radiance" value="900, 900, 900"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="-1.25, 0, 0"/><float name="radius" value="0.1"/>
        <emitter type="area"><rgb name="radiance" value="81, 81, 81"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="1.25, 0, 0"/><float name="radius" value="0.3"/>
        <emitter type="area"><rgb name="radiance" value="9, 9, 9"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="3.75, 0, 0"/><float name="radius" value="0.9"/>
        <emitter type="area"><rgb name="radiance" value="1, 1, 1"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" value="0, 7, 6"/><float name="radius" value="2"/>
        <emitter type="area"><rgb name="radiance" value="0.3, 0.3, 0.3"/></emitter>
    </shape>
</scene>
